// Profiling driver (not a test): runs CYCLES controller updates of one algorithm on the same moving
// feedback as cdcr-bench's controller_update, so that `valgrind --tool=callgrind` counts the
// instructions of a fixed amount of work (load-independent, unlike wall-clock timings).
// Instructions per update = (Ir(N2) - Ir(N1)) / (N2 - N1), which cancels the set-up.
//
//   cdcr-controller-profile ALGORITHM CYCLES     e.g. cdcr-controller-profile ann-fnitsmc 20000

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>

#include <yaml-cpp/yaml.h>

#include "controller/controller.hpp"
#include "model/nominal_model.hpp"

int main(int argc, char** argv) {
  using namespace cdcr;
  if (argc != 3 || std::string(argv[1]) == "--help") {
    std::fprintf(stderr, "usage: %s ALGORITHM CYCLES  (ALGORITHM: tsmc, fnitsmc, ann-fnitsmc, pid)\n", argv[0]);
    return argc == 2 ? 0 : 2;
  }
  char* end = nullptr;
  const long cycles = std::strtol(argv[2], &end, 10);
  if (end == argv[2] || *end != '\0' || cycles < 1) {
    std::fprintf(stderr, "%s: CYCLES = '%s' must be a positive integer\n", argv[0], argv[2]);
    return 2;
  }
  try {
    const model::NominalModel model{model::NominalParams{}};
    auto controller = control::make_controller(argv[1]);
    controller->configure(model, YAML::Node{});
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
