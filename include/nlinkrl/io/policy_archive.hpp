// The native reader of a TorchScript file (a zip archive): its records, and the module's
// attributes from data.pkl through a small pickle interpreter (the opcodes LibTorch writes for
// a module of tensors). Enough to run nlinkrl's own policy files without LibTorch; anything it
// does not understand is left to the LibTorch plugin.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace nlinkrl {

// A zip archive in memory: record names without the archive's top folder ("data.pkl",
// "extra/meta.json", "data/0", "code/__torch__.py").
class ZipArchive {
 public:
  // nullopt when `bytes` is not a zip archive this reader can read.
  static std::optional<ZipArchive> parse(std::string bytes);
  bool has(const std::string& name) const { return entries_.count(name) > 0; }
  // The record's bytes (stored or deflated, CRC-checked); nullopt when it is missing or damaged.
  std::optional<std::string> read(const std::string& name) const;
  // The stored size of a record (for tensor records: how many bytes it holds).
  std::uint64_t size(const std::string& name) const;

 private:
  struct Entry {
    std::uint16_t method = 0;
    std::uint32_t crc = 0;
    std::uint64_t compressed = 0, size = 0, offset = 0;  // offset: of the data
  };
  std::string bytes_;
  std::map<std::string, Entry> entries_;
};

// A tensor attribute of a pickled module: float32 or float64 values, contiguous.
struct ArchiveTensor {
  std::vector<std::int64_t> shape;
  std::vector<double> values;
  bool float64 = false;
};

// The module of data.pkl: its class ("__torch__.NlinkrlActor") and tensor attributes by name,
// in pickled order. nullopt (with *why) when the pickle has anything beyond that subset.
struct ArchiveModule {
  std::string class_name;
  std::vector<std::pair<std::string, ArchiveTensor>> tensors;
  const ArchiveTensor* find(const std::string& name) const;
};
// Tensor storages are the records data/<key>; a record shorter than its tensor sets
// *truncated (the file is damaged, not foreign).
std::optional<ArchiveModule> read_archive_module(const ZipArchive& zip, std::string* why, bool* truncated);

}  // namespace nlinkrl
