#include "nlinkrl/env/spring_damper_table.hpp"

#include <fmt/format.h>

#include "nlinkrl/util/error.hpp"

namespace nlinkrl {

SpringDamperTable::SpringDamperTable(int parts, std::vector<double> values)
    : parts_(parts), values_(std::move(values)) {
  if (parts < 1) throw UserError(fmt::format("spring-damper table: {} parts, need >= 1", parts));
  const size_t width = 2 * static_cast<size_t>(parts);
  if (values_.size() % width != 0)
    throw UserError(fmt::format("spring-damper table: {} values is not a whole number of rows of {}",
                                values_.size(), width));
  nonzero_.assign(values_.size() / width, 0);
  for (size_t i = 0; i < values_.size(); ++i) {
    const double x = values_[i];
    if (!valid_coefficient(x))
      throw UserError(fmt::format("spring-damper table: row {} {} {} must be finite and >= 0, got {}",
                                  i / width, i % width < static_cast<size_t>(parts) ? "stiffness" : "damping",
                                  i % static_cast<size_t>(parts), x));
    if (x != 0) nonzero_[i / width] = 1;
  }
}

}  // namespace nlinkrl
