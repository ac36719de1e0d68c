// Strict number parsing for user input: the whole token must be a finite number.
#pragma once

#include <string>
#include <vector>

namespace nlinkrl {

// Throws UserError "<what>: '<token>' is not a number" on anything else.
double parse_double(const std::string& token, const std::string& what);
// Comma-separated list of numbers, e.g. "0.1,0,-2e-3".
std::vector<double> parse_double_list(const std::string& text, const std::string& what);
// What an error line quotes of a user's value: the value, or its first bytes and its size
// when it is long (a 10 MB line is not echoed whole).
std::string excerpt(const std::string& value, std::size_t max_bytes = 80);
// One number per line (blank lines and lines starting with '#' skipped).
std::vector<double> read_number_lines(const std::string& path, const std::string& what);

}  // namespace nlinkrl
