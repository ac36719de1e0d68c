#include "nlinkrl/sweep/results_file.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <sstream>

#include <fmt/format.h>

#include "nlinkrl/util/atomic_file.hpp"
#include "nlinkrl/util/error.hpp"
#include "nlinkrl/util/read_file.hpp"

namespace nlinkrl {
namespace {

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> out;
  std::stringstream in(line);
  std::string f;
  while (std::getline(in, f, ',')) out.push_back(f);
  if (!line.empty() && line.back() == ',') out.emplace_back();
  return out;
}

}  // namespace

std::string join_csv(const std::vector<std::string>& fields) {
  for (const auto& f : fields)
    if (f.find_first_of(",\n\r\"") != std::string::npos)
      throw UserError(fmt::format("results value '{}' contains a comma, quote or line break", f));
  return fmt::format("{}", fmt::join(fields, ","));
}

std::vector<ResultRow> read_results(const std::string& path, std::string& header, int* torn) {
  const std::string text = read_file(path);
  std::vector<ResultRow> rows;
  int bad = 0;
  std::size_t begin = 0;
  bool first = true;
  std::size_t columns = 0;
  while (begin < text.size()) {
    const auto end = text.find('\n', begin);
    const bool complete = end != std::string::npos;
    const std::string line = text.substr(begin, complete ? end - begin : std::string::npos);
    begin = complete ? end + 1 : text.size();
    if (first) {
      if (!complete) throw UserError(fmt::format("'{}' has no complete header line", path));
      header = line;
      columns = split(line).size();
      first = false;
      continue;
    }
    ResultRow row;
    row.fields = split(line);
    char* stop = nullptr;
    if (!complete || row.fields.size() != columns || row.fields[0].empty() ||
        (row.cell = std::strtol(row.fields[0].c_str(), &stop, 10), *stop != '\0')) {
      ++bad;
      continue;
    }
    rows.push_back(std::move(row));
  }
  if (first) throw UserError(fmt::format("'{}' is empty (no header)", path));
  if (torn != nullptr) *torn = bad;
  return rows;
}

ResultsFile::ResultsFile(std::string path, const std::string& header) : path_(std::move(path)) {
  columns_ = split(header).size();
  if (!std::filesystem::exists(path_)) {
    write_file_atomic(path_, header + "\n");
  } else {
    std::string found;
    rows_ = read_results(path_, found, &torn_);
    if (found != header)
      throw UserError(fmt::format("'{}' has other columns than this sweep (was it made by another spec?)", path_));
    if (torn_ > 0) {  // rewrite without the torn lines before appending after them
      std::string text = header + "\n";
      for (const auto& r : rows_) text += join_csv(r.fields) + "\n";
      write_file_atomic(path_, text);
    }
  }
  fd_ = ::open(path_.c_str(), O_WRONLY | O_APPEND | O_CLOEXEC);
  if (fd_ < 0) throw UserError(fmt::format("cannot open '{}' for appending: {}", path_, std::strerror(errno)));
}

ResultsFile::~ResultsFile() {
  if (fd_ >= 0) ::close(fd_);
}

void ResultsFile::append(const std::vector<std::string>& fields) {
  if (fields.size() != columns_)
    throw UserError(fmt::format("results row has {} values, the header {}", fields.size(), columns_));
  const std::string line = join_csv(fields) + "\n";
  std::lock_guard<std::mutex> lock(mutex_);
  const ssize_t n = ::write(fd_, line.data(), line.size());  // one call: the line whole or not at all
  if (n != static_cast<ssize_t>(line.size()) || ::fsync(fd_) != 0)
    throw UserError(fmt::format("cannot append to '{}': {}", path_, std::strerror(errno)));
}

}  // namespace nlinkrl
