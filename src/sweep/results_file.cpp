#include "nlinkrl/sweep/results_file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <sstream>

#include <fmt/format.h>

#include "nlinkrl/util/atomic_file.hpp"
#include "nlinkrl/util/error.hpp"
#include "nlinkrl/util/parse.hpp"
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

std::vector<ResultRow> parse_results(const std::string& text, const std::string& path, const std::string& header,
                                     const ResultRowCheck& check, int* torn) {
  std::vector<ResultRow> rows;
  int bad = 0;
  std::size_t begin = 0;
  long line_no = 0;
  const std::size_t columns = split(header).size();
  while (begin < text.size()) {
    const auto end = text.find('\n', begin);
    const bool complete = end != std::string::npos;
    const std::string line = text.substr(begin, complete ? end - begin : std::string::npos);
    begin = complete ? end + 1 : text.size();
    ++line_no;
    if (line_no == 1) {
      if (!complete) throw UserError(fmt::format("'{}' has no complete header line", path));
      if (line != header) {
        const auto found = split(line), want = split(header);
        std::size_t c = 0;
        while (c < found.size() && c < want.size() && found[c] == want[c]) ++c;
        throw UserError(fmt::format("'{}' line 1: the header is not this sweep's: column {} is {} where this sweep has {} "
                                    "(was it made by another spec?)", path, c + 1,
                                    c < found.size() ? "'" + excerpt(found[c]) + "'" : std::string("missing"),
                                    c < want.size() ? "'" + want[c] + "'" : std::string("none")));
      }
      continue;
    }
    if (!complete) {  // the one place a crash mid-write leaves a part of a line
      ++bad;
      continue;
    }
    ResultRow row;
    row.fields = split(line);
    std::string why;
    if (row.fields.size() != columns) {
      why = fmt::format("{} values where the header has {}", row.fields.size(), columns);
    } else if (row.fields[0].empty() || row.fields[0].size() > 18 ||
               row.fields[0].find_first_not_of("0123456789") != std::string::npos) {
      why = fmt::format("the cell '{}' is not a whole number", excerpt(row.fields[0]));
    } else {
      row.cell = std::stol(row.fields[0]);
      if (check) why = check(row.fields);
    }
    if (!why.empty()) throw UserError(fmt::format("'{}' line {}: {}: '{}'", path, line_no, why, excerpt(line)));
    rows.push_back(std::move(row));
  }
  if (line_no == 0) throw UserError(fmt::format("'{}' is empty (no header)", path));
  if (torn != nullptr) *torn = bad;
  return rows;
}

std::vector<ResultRow> read_results(const std::string& path, const std::string& header, const ResultRowCheck& check,
                                    int* torn) {
  return parse_results(read_file(path), path, header, check, torn);
}

ResultsFile::ResultsFile(std::string path, const std::string& header, const ResultRowCheck& check)
    : path_(std::move(path)) {
  columns_ = split(header).size();
  if (!std::filesystem::exists(path_)) {
    write_file_atomic(path_, header + "\n");
  } else {
    rows_ = read_results(path_, header, check, &torn_);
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
  // Every append goes through this lock, so the size before it is where the line starts: a
  // short write (a full disk) is cut off again, and the next line never continues a part.
  struct stat before {};
  const bool sized = ::fstat(fd_, &before) == 0;
  const ssize_t n = ::write(fd_, line.data(), line.size());  // one call: the line whole or not at all
  if (n != static_cast<ssize_t>(line.size()) || ::fsync(fd_) != 0) {
    const int err = n < 0 ? errno : n != static_cast<ssize_t>(line.size()) ? ENOSPC : errno;
    if (sized && n > 0) (void)::ftruncate(fd_, before.st_size);
    throw UserError(fmt::format("cannot append to '{}': {}", path_, std::strerror(err)));
  }
}

}  // namespace nlinkrl
