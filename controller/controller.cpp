#include "controller/controller.hpp"

#include <stdexcept>
#include <string>

#include "controller/algorithms.hpp"

namespace cdcr::control {

std::string_view to_string(UpdateStatus status) noexcept {
  switch (status) {
    case UpdateStatus::kOk: return "ok";
    case UpdateStatus::kTensionSaturated: return "tension_saturated";
    case UpdateStatus::kUnreachable: return "unreachable";
    case UpdateStatus::kInvalidInput: return "invalid_input";
    case UpdateStatus::kNotActive: return "not_active";
  }
  return "unknown";
}

std::unique_ptr<Controller> make_controller(std::string_view algorithm) {
  if (algorithm == "tsmc") return std::make_unique<TsmcController>();
  if (algorithm == "fnitsmc") return std::make_unique<FnitsmcController>();
  if (algorithm == "ann-fnitsmc") return std::make_unique<AnnFnitsmcController>();
  if (algorithm == "pid") return std::make_unique<PidController>();
  std::string known;
  for (std::string_view a : kAlgorithms) known += (known.empty() ? "" : ", ") + std::string(a);
  throw std::invalid_argument("controller algorithm '" + std::string(algorithm) + "' is unknown (known: " + known + ")");
}

}  // namespace cdcr::control
