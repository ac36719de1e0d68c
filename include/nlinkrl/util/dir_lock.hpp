// An exclusive lock on a folder (flock on "<dir>/.lock", held for the object's life), so two
// processes never work in one output folder: the second gets a UserError naming the holder's
// PID and host. The kernel drops the lock when the holder dies, even by SIGKILL.
#pragma once

#include <string>

namespace nlinkrl {

class DirectoryLock {
 public:
  // `what` names the work in the message, e.g. "sweep".
  DirectoryLock(const std::string& dir, const std::string& what);
  ~DirectoryLock();
  DirectoryLock(const DirectoryLock&) = delete;
  DirectoryLock& operator=(const DirectoryLock&) = delete;

 private:
  int fd_ = -1;
};

}  // namespace nlinkrl
