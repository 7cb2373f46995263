// cdcr-plant-modes: the simulated rig's linearised modes about the pose a constant torque command holds.
#include <cmath>
#include <cstdio>
#include <numbers>
#include <exception>
#include <iostream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "config/archive.hpp"
#include "plant/modes.hpp"
#include "config/cli_checks.hpp"

int main(int argc, char** argv) {
  std::string config;
  bool water = false, air = false;
  std::vector<double> torque{0.03, 0.03, 0.03, 0.03};
  double max_frequency = 200.0;
  CLI::App app{"cdcr-plant-modes: linearises the simulated rig (plant/) about the static pose that a constant\n"
               "torque command holds (four equal torques: straight), in still water or air, and prints each\n"
               "oscillatory mode's natural frequency, damping ratio and where its kinetic energy is."};
  app.add_option("--config", config, "YAML file with a plant: section (default: the code defaults = "
                                     "deploy/config/plant_rig.yaml)")
      ->check(CLI::ExistingFile);
  auto* w = app.add_flag("--water", water, "under water (overrides the file's plant.water.enabled)");
  app.add_flag("--air", air, "in air (overrides the file's plant.water.enabled)")->excludes(w);
  app.add_option("--torque", torque, "output torques of motors 0..3, N m (default 0.03 each: 2 N per cable)")
      ->expected(4);
  app.add_option("--max-frequency", max_frequency, "print modes up to this natural frequency, rad/s (default 200)")
      ->check(cdcr::cli::kPositive);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;  // --help is 0; every bad input 2
  }

  cdcr::plant::PlantParams params;
  cdcr::plant::ModesOptions options;
  try {
    if (!config.empty()) {
      const auto file = cdcr::config::ConfigFile::load(config);
      params = cdcr::config::read_params<cdcr::plant::PlantParams>(file.section("plant"));
    }
    if (water) params.water.enabled = true;
    if (air) params.water.enabled = false;
    for (int i = 0; i < cdcr::kNumCables; ++i) options.torque_Nm[i] = torque[i];
    options.max_frequency_radps = max_frequency;
    params.validate();
  } catch (const std::exception& e) {  // std::invalid_argument from the file or the parameters
    std::cerr << "cdcr-plant-modes: " << e.what() << "\n";
    return 2;
  }
  cdcr::plant::ModesResult r;
  try {
    r = cdcr::plant::linear_modes(params, options);
  } catch (const std::invalid_argument& e) {
    std::cerr << "cdcr-plant-modes: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "cdcr-plant-modes: " << e.what() << "\n";
    return 1;
  }

  const auto& p = params;
  std::printf("plant: %s, %s; springs %s, cable friction %s, linear water drag %s\n",
              config.empty() ? "code defaults" : config.c_str(), p.water.enabled ? "water (current off)" : "air",
              p.springs.enabled ? (p.springs.clamped ? "clamped" : "point-to-point") : "off",
              p.cables.friction_enabled ? "on" : "off",
              p.water.enabled ? (p.water.linear_drag_enabled ? "on" : "off") : "n/a (air)");
  const double gap_m = p.rod.length_m / p.disks.count;
  if (p.springs.enabled && p.springs.clamped) {
    const cdcr::plant::ClampedSpringRates k = cdcr::plant::clamped_spring_rates(p.springs, gap_m);
    const double k_axial = p.springs.wire_shear_modulus_Pa * std::pow(p.springs.wire_diameter_m, 4) /
                           (8.0 * std::pow(p.springs.mean_coil_diameter_m, 3) * p.springs.active_coils);
    const double r2 = p.springs.radius_m * p.springs.radius_m;
    std::printf("clamped spring (d %.3g mm, D %.3g mm, n %.3g, L %.3g mm): axial %.1f N/m, lateral (fixed-fixed) %.1f N/m, "
                "bending (free offset) %.4f N m/rad, own-axis torsion %.4f N m/rad; %d per gap: shear %.0f N/m, torsion %.4f N m/rad "
                "(rod alone: shear %.0f N/m, torsion %.4f N m/rad)\n",
                p.springs.wire_diameter_m * 1e3, p.springs.mean_coil_diameter_m * 1e3, p.springs.active_coils,
                gap_m * 1e3, k_axial, k.k_vv, k.k_tt - k.k_vt * k.k_vt / k.k_vv, k.k_twist,
                p.springs.per_gap, p.springs.per_gap * k.k_vv, p.springs.per_gap * (k.k_vv * r2 + k.k_twist),
                p.rod.shear_coefficient * p.rod.shear_modulus_Pa * std::numbers::pi * p.rod.diameter_m *
                    p.rod.diameter_m / 4.0 / gap_m,
                p.rod.shear_modulus_Pa * std::numbers::pi * std::pow(p.rod.diameter_m, 4) / 32.0 / gap_m);
  }
  if (p.water.enabled && p.water.linear_drag_enabled) {
    const cdcr::plant::LinearDrag c = cdcr::plant::linear_drag_coefficients(
        p.water, p.disks.diameter_m / 2, p.disks.thickness_m, p.rod.diameter_m);
    std::printf("linear drag at %.3g rad/s: disk lateral %.3g N s/m, rod %.3g N s/m per gap, disk axial %.3g N s/m, "
                "disk spin %.3g N m s/rad, rocking %.3g N m s/rad\n",
                p.water.linear_drag_reference_frequency_radps, c.disk_lateral, c.rod_per_m * gap_m, c.disk_axial,
                c.disk_spin, c.disk_rock);
  }
  std::printf("torque [%.4g %.4g %.4g %.4g] N m -> tensions [%.3f %.3f %.3f %.3f] N, tip [%.2f %.2f %.2f] mm; "
              "equilibrium residual %.2g (SI), %d Newton steps\n",
              options.torque_Nm[0], options.torque_Nm[1], options.torque_Nm[2], options.torque_Nm[3], r.tension_N[0],
              r.tension_N[1], r.tension_N[2], r.tension_N[3], r.tip_W_m.x() * 1e3, r.tip_W_m.y() * 1e3,
              r.tip_W_m.z() * 1e3, r.residual, r.newton_iterations);
  std::printf("%zu oscillatory modes up to %g rad/s (%d real eigenvalues: overdamped or static)\n", r.modes.size(),
              options.max_frequency_radps, r.overdamped_count);
  std::printf("   #  omega_n rad/s     f Hz   zeta %%  shape    kinetic energy %%: bend-x bend-y  twist  axial  motor\n");
  int i = 0;
  for (const auto& m : r.modes)
    std::printf("%4d %14.3f %8.3f %8.3f  %-8s %25.1f %6.1f %6.1f %6.1f %6.1f\n", ++i, m.natural_frequency_radps,
                m.frequency_Hz, m.damping_ratio * 100.0, m.shape.c_str(), m.shares.bend_x * 100,
                m.shares.bend_y * 100, m.shares.twist * 100, m.shares.axial * 100, m.shares.motor * 100);
  return 0;
}
