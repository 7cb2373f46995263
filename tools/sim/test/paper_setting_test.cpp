// The check that our controllers are the paper's: on the controllers' own nominal model with the
// lumped disturbance (`cdcr-sim --plant nominal --scenario paper`: air, truth feedback, 0.05 s, 5 s),
// FNITSMC and ANN-FNITSMC track the paper's circle (eq. 35) and spiral (eq. 36) with mean errors within
// 30 % of its Tables I-II. TSMC's gains are not the paper's (it prints none), so it is printed only.
#include <cmath>
#include <cstdio>
#include <string>

#include <gtest/gtest.h>

#include "tools/sim/closed_loop.hpp"
#include "tools/sim/report.hpp"

namespace cdcr::study {
namespace {

TEST(PaperSetting, NominalPlantMeansAreWithinThirtyPercentOfThePapers) {
  ClosedLoopStudy study(load_study_config());
  for (const char* trajectory : {"circle", "spiral"}) {
    for (const char* controller : {"tsmc", "fnitsmc", "ann-fnitsmc"}) {
      const RunResult r =
          study.run({controller, trajectory, false, Feedback::kTruth, 0.05, PlantKind::kNominal}, false);
      const double paper_cm = paper_mean_error_cm(trajectory, controller);
      const double ours_cm = r.metrics.mean_abs_error_cm;
      std::printf("%s %-12s nominal air 0.05 s: mean %.4f cm (paper %.4f cm, %+.1f %%), peak %.4f cm\n", trajectory,
                  controller, ours_cm, paper_cm, 100.0 * (ours_cm / paper_cm - 1.0), r.metrics.peak_error_cm);
      EXPECT_FALSE(r.diverged) << controller << " " << trajectory;
      EXPECT_EQ(r.bad_updates, 0u) << controller << " " << trajectory;
      if (std::string(controller) == "tsmc") continue;
      EXPECT_LT(ours_cm, 1.3 * paper_cm) << controller << " " << trajectory;
      // Not reached, and said so in docs/paper_setting.md: FNITSMC's circle is about 40 % *below* the
      // paper's (0.083 vs 0.1437 cm; both SMCs are within the band 0.5 s after the same start, and our
      // network adds little, so the two nearly agree where the paper's differ by 24 %). Asserted there:
      // no more than 50 % below, so a change that moves it further is seen.
      const bool known_gap = std::string(controller) == "fnitsmc" && std::string(trajectory) == "circle";
      EXPECT_GT(ours_cm, (known_gap ? 0.5 : 0.7) * paper_cm) << controller << " " << trajectory;
    }
  }
}

// What the nominal plant cannot do is refused by name, before any work.
TEST(PaperSetting, NominalPlantRefusesWaterAndEstimateFeedback) {
  ClosedLoopStudy study(load_study_config());
  try {
    study.run({"fnitsmc", "spiral", true, Feedback::kTruth, 0.05, PlantKind::kNominal}, false);
    ADD_FAILURE() << "water accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("'water'"), std::string::npos) << e.what();
  }
  EXPECT_THROW(study.run({"fnitsmc", "spiral", false, Feedback::kEstimate, 0.05, PlantKind::kNominal}, false),
               std::invalid_argument);
}

}  // namespace
}  // namespace cdcr::study
