// Files for later use are written to "<path>.tmp.<pid>", fsync'ed and renamed over <path>
// (then the directory is fsync'ed), so a crash never leaves a torn file behind. A symlink is
// kept (its target is replaced); a device, pipe or socket (/dev/null, a FIFO) is written to.
// Every failure is a UserError naming the path and the system's reason, and removes the
// temporary file.
#pragma once

#include <functional>
#include <ostream>
#include <string>

namespace nlinkrl {

// kSynced (files for later use): fsync'ed before and after the rename. kRenamed (a log rewritten
// often, made durable by a later synced write): renamed only, so a killed process still never
// leaves a torn file, but after a power loss the file may be an older version.
enum class Durability { kSynced, kRenamed };

void write_file_atomic(const std::string& path, const std::string& content,
                       Durability durability = Durability::kSynced);
// The same, for writers that stream (the callback fills an in-memory stream first).
void write_file_atomic(const std::string& path, const std::function<void(std::ostream&)>& fill);
// Temporary name beside `path` for writers that produce the file themselves (then rename).
std::string temporary_path_for(const std::string& path);
void rename_over(const std::string& from, const std::string& to);

// Removes the files in `dir` left by processes that died before cleaning up: names with
// `marker` followed by a process id (then the end of the name or a '.') whose process no
// longer exists on this machine; with `anchored`, the name must start with the marker
// (".NAME.animate-"), else it may hold it anywhere ("progress.csv.tmp."). Returns how many.
int remove_stale_temporaries(const std::string& dir, const std::string& marker, bool anchored);

}  // namespace nlinkrl
