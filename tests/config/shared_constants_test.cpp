// A rig constant changed in one place, rig.spool_radius_m, reaches every service's typed configuration:
// the plant's motors, the bridge, the estimator's EKF and model, the controllers' model, and the
// offline study. Without it every one keeps the one code default (model/rig_constants.hpp). The same for
// the tension floor, declared in controllers.allocation.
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

// The tension floor is declared once, as controllers.allocation.pretension_N: the controllers, the
// study and the bridge's failsafe take it; a bridge value beside a different one is refused, and alone
// (a file without controllers: the emulated rig) it is the bridge's.
TEST(SharedConstants, ThePretensionIsTheControllersFloorForTheBridgeToo) {
  const auto dir = std::filesystem::temp_directory_path();
  const auto path = dir / ("cdcr_pretension_" + std::to_string(::getpid()) + ".yaml");
  std::ofstream(path) << "controllers:\n  allocation:\n    pretension_N: 3.5\n";
  EXPECT_DOUBLE_EQ(config::load_service_config<bridge::BridgeConfig>(path.string()).logic.pretension_N, 3.5);
  EXPECT_DOUBLE_EQ(config::load_service_config<control::ControllerServiceConfig>(path.string()).controllers.allocation.pretension_N,
                   3.5);
  EXPECT_DOUBLE_EQ(study::load_study_config({path}).controllers.allocation.pretension_N, 3.5);
  EXPECT_DOUBLE_EQ(config::load_service_config<bridge::BridgeConfig>("").logic.pretension_N, kPretension_N);
  EXPECT_DOUBLE_EQ(config::load_service_config<control::ControllerServiceConfig>("").controllers.allocation.pretension_N,
                   kPretension_N);

  std::ofstream(path) << "controllers:\n  allocation:\n    pretension_N: 3.5\nmotor_bridge:\n  pretension_N: 2.0\n";
  try {
    (void)config::load_service_config<bridge::BridgeConfig>(path.string());
    ADD_FAILURE() << "two different pretensions accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("motor_bridge.pretension_N = 2 differs from"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("controllers.allocation.pretension_N = 3.5"), std::string::npos) << e.what();
  }
  std::ofstream(path) << "controllers:\n  allocation:\n    pretension_N: 3.5\nmotor_bridge:\n  pretension_N: 3.5\n";
  EXPECT_DOUBLE_EQ(config::load_service_config<bridge::BridgeConfig>(path.string()).logic.pretension_N, 3.5);
  // The emulated rig's file: no controllers, the bridge's own 0.
  EXPECT_DOUBLE_EQ(config::load_service_config<bridge::BridgeConfig>(std::string(CDCR_SOURCE_DIR) +
                                                                     "/deploy/config/rig_hardware_emulated.yaml")
                       .logic.pretension_N,
                   0.0);
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace cdcr
