#include "nlinkrl/util/same_file.hpp"

#include <sys/stat.h>

#include <filesystem>
#include <optional>

#include <fmt/format.h>

#include "nlinkrl/util/error.hpp"

namespace nlinkrl {
namespace {

namespace fs = std::filesystem;

// What makes two paths one file: the inode of an existing regular file, else (nothing there
// yet) the normalised absolute name; nullopt for devices, pipes, sockets and directories.
struct Identity {
  bool exists = false;
  dev_t dev = 0;
  ino_t ino = 0;
  std::string name;
  bool operator==(const Identity& o) const {
    return exists == o.exists && (exists ? dev == o.dev && ino == o.ino : name == o.name);
  }
};

std::optional<Identity> identity_of(const std::string& path) {
  struct stat st {};
  Identity id;
  if (::stat(path.c_str(), &st) == 0) {
    if (!S_ISREG(st.st_mode)) return std::nullopt;
    id.exists = true;
    id.dev = st.st_dev;
    id.ino = st.st_ino;
    return id;
  }
  std::error_code ec;
  const fs::path abs = fs::weakly_canonical(fs::absolute(path, ec), ec);
  id.name = ec ? path : abs.lexically_normal().string();
  return id;
}

}  // namespace

void refuse_output_overwriting(const std::vector<NamedPath>& inputs, const std::vector<NamedPath>& outputs) {
  std::vector<std::pair<const NamedPath*, Identity>> seen;
  for (const auto* list : {&inputs, &outputs}) {
    for (const auto& p : *list) {
      if (p.path.empty()) continue;
      const auto id = identity_of(p.path);
      if (!id) continue;
      if (list == &outputs) {
        for (const auto& [other, other_id] : seen)
          if (other_id == *id)
            throw UserError(fmt::format("{} '{}' is the same file as {} '{}'; write it to another path", p.what, p.path,
                                        other->what, other->path));
      }
      seen.emplace_back(&p, *id);
    }
  }
}

}  // namespace nlinkrl
