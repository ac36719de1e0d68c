// Outputs that would overwrite an input (`eval p.pt --dump-actions p.pt`), or each other, are
// refused before any work: by file identity (st_dev, st_ino, after symlinks), so another
// spelling, a symlink or a hard link of the input is caught too; a file that does not exist
// yet is compared by its absolute, normalised name. Devices, pipes and sockets are never
// "the same file" (writing /dev/null twice is fine).
#pragma once

#include <string>
#include <vector>

namespace nlinkrl {

struct NamedPath {
  std::string what;  // how the message names it: "--dump-actions", "the policy"
  std::string path;  // "" is skipped (an option not given)
};

// UserError "<output> 'P' is the same file as <input> 'Q'; ..." for the first clash.
void refuse_output_overwriting(const std::vector<NamedPath>& inputs, const std::vector<NamedPath>& outputs);

}  // namespace nlinkrl
