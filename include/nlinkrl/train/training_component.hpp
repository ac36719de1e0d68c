// A part of the training loop that a checkpoint carries (SB3's components each save and load
// their own state): the resume file holds each one's to_json() under its name, and a resume
// hands it back to from_json(), which checks it against the component's config and throws
// UserError (naming the field) when it does not fit. from_json overwrites the whole state, so
// a checkpoint that fails half-way is simply overwritten by the next one tried.
#pragma once

#include <nlohmann/json.hpp>

namespace nlinkrl {

class TrainingComponent {
 public:
  virtual ~TrainingComponent() = default;
  virtual const char* name() const = 0;  // its key in the resume file
  virtual nlohmann::json to_json() const = 0;
  virtual void from_json(const nlohmann::json& j) = 0;
};

}  // namespace nlinkrl
