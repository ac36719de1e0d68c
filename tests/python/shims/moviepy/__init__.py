"""A test-only stand-in for moviepy (not a Debian package): just the ImageSequenceClip that
Gymnasium's RecordVideo writes with, encoding through ffmpeg. Not part of nlinkrl."""
