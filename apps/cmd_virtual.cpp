// demcal virtual: run the virtual bench test for every row of a dataset.
#include <cmath>
#include <cstdio>
#include <iostream>

#include "command.hpp"
#include "demcal/calib/compare.hpp"
#include "demcal/calib/dataset.hpp"

namespace demcal::app {

namespace {
nlohmann::json RowInputs(const calib::Dataset& d, std::size_t i) {
  using namespace calib;
  nlohmann::json j;
  j["pair"] = std::string(ToString(RowPair(d, i)));
  switch (d.test) {
    case BenchTest::kFreeFall:
      if (d.bounce_train) {
        const auto& r = d.free_fall[i];
        j["bounce"] = r.bounce;
        j["trial"] = r.trial.value_or(0);
        j["first_interval_s"] = r.first_interval_s;
        j["line"] = r.source_line;
        if (d.has_nominal_height && std::isfinite(r.nominal_drop_height_m)) j["nominal_drop_height_m"] = r.nominal_drop_height_m;
      } else {
        j["drop_height_m"] = d.free_fall[i].drop_height_m;
      }
      break;
    case BenchTest::kInclinedPlane:
      j["body_spheres"] = d.inclined_plane[i].body_spheres;
      j["added_mass_kg"] = d.inclined_plane[i].added_mass_kg;
      j["tilt_rate_deg_per_s"] = d.inclined_plane[i].tilt_rate_deg_per_s;
      break;
    case BenchTest::kLaunchRamp:
      j["ramp_angle_deg"] = d.launch_ramp[i].ramp_angle_deg;
      j["release_height_m"] = d.launch_ramp[i].release_height_m;
      break;
  }
  return j;
}
}  // namespace

void RegisterVirtual(CLI::App& app, Common& common, Runner& runner) {
  struct Args {
    std::string test, params, data;
    bool air = false;
    double slide_threshold_m = 0.5e-3;
    double dt = 0;
  };
  auto a = std::make_shared<Args>();
  CLI::App* sub = app.add_subcommand("virtual", "run the DEM virtual bench test for every row of a data file");
  sub->add_option("--test", a->test, "free_fall | inclined_plane | launch_ramp")->required();
  sub->add_option("--params", a->params, "parameter set (TOML)")->required();
  sub->add_option("--data", a->data, "data CSV (or folder); the measured column may be absent")->required();
  sub->add_option("--slide-threshold-m", a->slide_threshold_m,
                  "inclined plane: onset when the body has slipped this far on the plate (m, default 0.5e-3); set it to how the lab detects motion");
  sub->add_flag("--air", a->air, "ambient air drag and buoyancy (dataset air properties)");
  sub->add_option("--dt", a->dt, "time step in s (default: undamped contact time / 50 or / 20)");
  sub->callback([&runner, &common, a] {
    runner = [&common, a] {
      using namespace demcal::calib;
      const BenchTest test = ParseBenchTest(a->test);
      const ParameterSet set = LoadParameterSet(a->params);
      const Dataset d = LoadDataset(test, a->data);
      VirtualTestOptions o;
      o.air = a->air;
      o.slide_threshold_m = a->slide_threshold_m;
      o.time_step_s = a->dt;
      std::vector<std::string> errors;
      const std::vector<double> pred = PredictDataset(d, set, o, &errors);
      nlohmann::json rows = nlohmann::json::array();
      std::fprintf(stderr, "demcal virtual: %s, set '%s', %zu rows (%s)\n", std::string(ToString(test)).c_str(),
                   set.name.c_str(), d.RowCount(), d.csv_path.c_str());
      int failed = 0;
      for (std::size_t i = 0; i < d.RowCount(); ++i) {
        nlohmann::json j = RowInputs(d, i);
        const double m = RowMeasured(d, i);
        if (!std::isnan(m)) j["measured"] = m;
        if (std::isnan(pred[i])) {
          j["predicted"] = nullptr;
          j["error"] = errors[i];
          ++failed;
          std::fprintf(stderr, "  row %zu: failed: %s\n", i + 1, errors[i].c_str());
        } else {
          j["predicted"] = pred[i];
          char measured[48] = "";
          if (!std::isnan(m)) std::snprintf(measured, sizeof measured, " measured %.6g", m);
          std::fprintf(stderr, "  row %3zu %s predicted %.6g%s\n", i + 1, std::string(ToString(RowPair(d, i))).c_str(),
                       pred[i], measured);
        }
        rows.push_back(j);
      }
      EmitJson(common, {{"test", std::string(ToString(test))},
                        {"params", a->params},
                        {"unit", std::string(d.Unit())},
                        {"form", d.bounce_train ? "bounce_train" : "standard"},
                        {"failed", failed},
                        {"rows", rows}});
      return 0;
    };
  });
}

}  // namespace demcal::app
