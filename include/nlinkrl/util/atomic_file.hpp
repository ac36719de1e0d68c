// Files for later use are written to "<path>.tmp.<pid>" and renamed over <path>, so a crash
// never leaves a torn file behind.
#pragma once

#include <functional>
#include <ostream>
#include <string>

namespace nlinkrl {

// Writes `content` to `path` atomically; throws UserError when the directory is not writable.
void write_file_atomic(const std::string& path, const std::string& content);
// The same, for writers that stream (the callback fills the stream).
void write_file_atomic(const std::string& path, const std::function<void(std::ostream&)>& fill);
// Temporary name beside `path` for writers that produce the file themselves (then rename).
std::string temporary_path_for(const std::string& path);
void rename_over(const std::string& from, const std::string& to);

}  // namespace nlinkrl
