#include "touchcal/errors.h"

namespace touchcal {

InputError::InputError(std::string file, std::string field,
                       const std::string& message)
    : std::runtime_error(file + ": " + (field.empty() ? "" : field + ": ") +
                         message),
      file_(std::move(file)),
      field_(std::move(field)) {}

}  // namespace touchcal
