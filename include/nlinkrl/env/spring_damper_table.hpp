// Rows of spring-damper coefficients (spring_dampers.hpp), each row one set for the cart and
// every joint, checked once when the table is made: finite and >= 0. A PendulumBatch takes a
// row of it with no further checks, which is what makes a per-step curriculum cheap (the
// per-value validation of set_spring_dampers(SpringDampers) costs as much as the copy).
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "nlinkrl/env/spring_dampers.hpp"

namespace nlinkrl {

class SpringDamperTable {
 public:
  SpringDamperTable() = default;
  // `values` holds rows of 2 * parts values: k_0..k_N, then d_0..d_N. UserError naming the
  // first non-finite or negative value, or a size that is not a whole number of rows.
  SpringDamperTable(int parts, std::vector<double> values);

  int parts() const { return parts_; }  // N + 1
  long rows() const { return static_cast<long>(nonzero_.size()); }
  bool empty() const { return nonzero_.empty(); }
  const double* stiffness(long row) const { return values_.data() + offset(row); }
  const double* damping(long row) const { return values_.data() + offset(row) + parts_; }
  // False when every coefficient of the row is zero (the unassisted system).
  bool any(long row) const { return nonzero_[static_cast<size_t>(row)] != 0; }

 private:
  size_t offset(long row) const { return static_cast<size_t>(row) * 2 * static_cast<size_t>(parts_); }

  int parts_ = 0;
  std::vector<double> values_;
  std::vector<std::uint8_t> nonzero_;
};

}  // namespace nlinkrl
