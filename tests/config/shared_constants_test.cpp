// A rig constant changed in one place, rig.spool_radius_m, reaches every service's typed configuration:
// the plant's motors, the bridge, the estimator's EKF and model, the controllers' model, and the
// offline study. Without it every one keeps the one code default (model/rig_constants.hpp).
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>
#include <unistd.h>

#include "config/config.hpp"
#include "controller/service/controller_service.hpp"
#include "estimator/service/imu_estimator.hpp"
#include "model/rig_constants.hpp"
#include "motor_bridge/bridge_config.hpp"
#include "plant/service/plant_service_config.hpp"
#include "tools/sim/study_config.hpp"

namespace cdcr {
namespace {

struct SpoolRadii {
  double plant, bridge, ekf, estimator_model, controller_model, study_plant, study_model, study_ekf;
};

// The study (cdcr-sim) reads its own sections only; `study_too` false for a file with the services' too.
SpoolRadii spool_radii(const std::string& file, bool study_too = true) {
  const auto plant = config::load_service_config<plant_service::PlantServiceConfig>(file);
  const auto bridge = config::load_service_config<bridge::BridgeConfig>(file);
  const auto estimator = config::load_service_config<estimation::ImuEstimatorConfig>(file);
  const auto controller = config::load_service_config<control::ControllerServiceConfig>(file);
  const auto study = study::load_study_config(
      file.empty() || !study_too ? std::vector<std::filesystem::path>{} : std::vector<std::filesystem::path>{file});
  return {plant.plant.motors.spool_radius_m, bridge.logic.spool_radius_m, estimator.ekf.spool_radius_m,
          estimator.model.spool_radius_m,    controller.model.spool_radius_m, study.plant.motors.spool_radius_m,
          study.model.spool_radius_m,        study.estimator.spool_radius_m};
}

void expect_all(const SpoolRadii& r, double value) {
  for (const double v : {r.plant, r.bridge, r.ekf, r.estimator_model, r.controller_model, r.study_plant,
                         r.study_model, r.study_ekf})
    EXPECT_DOUBLE_EQ(v, value);
}

TEST(SharedConstants, OneRigValueReachesEveryServicesTypedConfig) {
  expect_all(spool_radii(""), kSpoolRadius_m);
  const auto path = std::filesystem::temp_directory_path() / ("cdcr_rig_" + std::to_string(::getpid()) + ".yaml");
  std::ofstream(path) << "rig:\n  spool_radius_m: 0.02\n";
  expect_all(spool_radii(path.string()), 0.02);
  // The system file as shipped: the one value of rig.yaml everywhere.
  expect_all(spool_radii(std::string(CDCR_SOURCE_DIR) + "/deploy/config/system.yaml", false), kSpoolRadius_m);
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace cdcr
