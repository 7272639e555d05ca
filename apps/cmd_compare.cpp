// demcal compare: parameter sets side by side against bench data.
#include <cmath>
#include <cstdio>
#include <sstream>

#include "command.hpp"
#include "demcal/calib/compare.hpp"
#include "demcal/calib/input_error.hpp"

namespace demcal::app {

void RegisterCompare(CLI::App& app, Common& common, Runner& runner) {
  struct Args {
    std::string sets, data;
    bool air = false;
  };
  auto a = std::make_shared<Args>();
  CLI::App* sub = app.add_subcommand("compare", "compare parameter sets against bench data (RMSE, bias, residuals)");
  sub->add_option("--sets", a->sets, "comma-separated parameter sets, e.g. A.toml,B.toml")->required();
  sub->add_option("--data", a->data, "folder with free_fall.csv / inclined_plane.csv / launch_ramp.csv")->required();
  sub->add_flag("--air", a->air, "ambient air drag and buoyancy in the virtual tests");
  sub->callback([&runner, &common, a] {
    runner = [&common, a] {
      using namespace demcal::calib;
      std::vector<ParameterSet> sets;
      std::stringstream ss(a->sets);
      std::string path;
      while (std::getline(ss, path, ','))
        if (!path.empty()) sets.push_back(LoadParameterSet(path));
      if (sets.empty()) throw InputError::Key("", 0, "sets", "\"" + a->sets + "\"", "needs at least one parameter set");
      VirtualTestOptions o;
      o.air = a->air;
      const ComparisonReport rep = CompareParameterSets(sets, a->data, o);
      std::fprintf(stderr, "demcal compare: %zu sets against %s\n", sets.size(), a->data.c_str());
      std::fprintf(stderr, "  %-16s", "test");
      for (const auto& s : rep.sets) std::fprintf(stderr, " | %-34s", s.name.c_str());
      std::fprintf(stderr, "\n");
      for (std::size_t t = 0; t < rep.tests.size(); ++t) {
        std::fprintf(stderr, "  %-16s", std::string(ToString(rep.tests[t])).c_str());
        for (const auto& s : rep.sets) {
          const TestComparison& c = s.tests[t];
          std::fprintf(stderr, " | rmse %9.4g bias %+9.3g rel %5.1f%%", c.rmse, c.bias, 100 * c.relative_rmse);
        }
        std::fprintf(stderr, "\n");
      }
      std::fprintf(stderr, "  %-16s", "score (rank)");
      for (const auto& s : rep.sets) std::fprintf(stderr, " | %6.2f %% (rank %d)                 ", 100 * s.score, s.rank);
      std::fprintf(stderr, "\n");
      nlohmann::json sets_j = nlohmann::json::array(), ranking = nlohmann::json::array();
      for (const auto& s : rep.sets) {
        nlohmann::json tests = nlohmann::json::object();
        for (const auto& c : s.tests) {
          nlohmann::json rows = nlohmann::json::array();
          for (std::size_t i = 0; i < c.measured.size(); ++i) {
            nlohmann::json r = {{"row", i + 1},
                                {"pair", std::string(ToString(c.pair[i]))},
                                {"measured", c.measured[i]},
                                {"predicted", JsonNumber(c.predicted[i])},
                                {"residual", JsonNumber(c.residual[i])}};
            if (!c.errors[i].empty()) r["error"] = c.errors[i];
            rows.push_back(r);
          }
          tests[std::string(ToString(c.test))] = {{"data", c.csv_path}, {"rmse", JsonNumber(c.rmse)},
                                                  {"bias", JsonNumber(c.bias)},    {"relative_rmse", JsonNumber(c.relative_rmse)},
                                                  {"n", c.n},               {"failed", c.failed},
                                                  {"rows", rows}};
        }
        sets_j.push_back({{"name", s.name}, {"path", s.path}, {"score", s.score}, {"rank", s.rank}, {"tests", tests}});
      }
      std::vector<std::pair<int, std::string>> order;
      for (const auto& s : rep.sets) order.emplace_back(s.rank, s.name);
      std::sort(order.begin(), order.end());
      for (const auto& [rank, name] : order) ranking.push_back(name);
      nlohmann::json tests_j = nlohmann::json::array();
      for (BenchTest t : rep.tests) tests_j.push_back(std::string(ToString(t)));
      EmitJson(common, {{"data", rep.data_dir},
                        {"tests", tests_j},
                        {"score", "root mean square over tests of the relative RMSE of the predictions"},
                        {"ranking", ranking},
                        {"sets", sets_j}});
      return 0;
    };
  });
}

}  // namespace demcal::app
