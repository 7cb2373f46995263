// Profiling driver (not a test): runs CYCLES controller updates of one algorithm on the same moving
// feedback as cdcr-bench's controller_update, so that `valgrind --tool=callgrind` counts the
// instructions of a fixed amount of work (load-independent, unlike wall-clock timings).
// Instructions per update = (Ir(N2) - Ir(N1)) / (N2 - N1), which cancels the set-up.
//
//   cdcr-controller-profile ALGORITHM CYCLES     e.g. cdcr-controller-profile ann-fnitsmc 20000

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <memory>
#include <string>


#include "controller/controller.hpp"
#include "controller/controller_params.hpp"
#include "model/nominal_model.hpp"

int main(int argc, char** argv) {
  using namespace cdcr;
  constexpr long kMaxCycles = 1'000'000'000;
  const char* usage =
      "usage: cdcr-controller-profile ALGORITHM CYCLES\n"
      "Runs CYCLES updates (1..1000000000) of ALGORITHM (tsmc, fnitsmc, ann-fnitsmc, pid) on the moving feedback\n"
      "of cdcr-bench's controller_update, for valgrind --tool=callgrind: instructions per update =\n"
      "(Ir(N2) - Ir(N1)) / (N2 - N1). Prints the last tensions and a checksum.\n"
      "Exit codes: 0 ok, 1 the run failed, 2 bad arguments.\n";
  if (argc == 2 && (std::string(argv[1]) == "--help" || std::string(argv[1]) == "-h")) {
    std::fputs(usage, stdout);
    return 0;
  }
  if (argc != 3) {
    std::fputs(usage, stderr);
    return 2;
  }
  char* end = nullptr;
  errno = 0;
  const long cycles = std::strtol(argv[2], &end, 10);
  if (end == argv[2] || *end != '\0' || errno == ERANGE || cycles < 1 || cycles > kMaxCycles) {
    std::fprintf(stderr, "%s: CYCLES = '%s' must be an integer in 1..%ld\n", argv[0], argv[2], kMaxCycles);
    return 2;
  }
  std::unique_ptr<control::Controller> controller;
  try {
    controller = control::make_controller(argv[1]);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: %s\n", argv[0], e.what());
    return 2;
  }
  try {
    const model::NominalModel model{model::NominalParams{}};
    controller->configure(model, control::ControllersParams{});
    control::ControlInput in;
    in.reference.p_m << 0.2, 0.0, 0.1;
    in.reference.v_mps << 0.0, 0.0126, 0.0;
    in.p_WT_m = in.reference.p_m + Vec3(0.004, -0.002, 0.001);
    control::ControlOutput out;
    controller->activate(in, nullptr);
    double checksum = 0.0;
    for (long k = 1; k <= cycles; ++k) {
      in.t_s = static_cast<double>(k) * 1e-3;
      in.v_WT_mps.x() = 1e-3 * std::sin(0.01 * static_cast<double>(k));
      controller->update(in, 1e-3, out);
      checksum += out.tension_N.sum();
    }
    std::printf("%s: %ld updates, last tensions %.17g %.17g %.17g %.17g, checksum %.17g\n", argv[1], cycles,
                out.tension_N(0), out.tension_N(1), out.tension_N(2), out.tension_N(3), checksum);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: %s\n", argv[0], e.what());
    return 1;
  }
  return 0;
}
