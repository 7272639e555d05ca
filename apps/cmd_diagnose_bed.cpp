// demcal diagnose-bed: the bed-level diagnosis of issue 13 (point 3). Reads a
// manifest of U_ms holds studies (baseline and candidate extensions, each
// with its 95 % interval), prints the deviation from the measured U_ms per
// load and criterion, each candidate's effect and verdict, and the
// conclusion; writes JSON (--json to stdout, --out FILE) and the markdown
// tables (--markdown FILE) for docs/validation.md.
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "command.hpp"
#include "demcal/calib/bed_diagnosis.hpp"
#include "demcal/calib/input_error.hpp"
#include "demcal/dem/durable_file.hpp"

namespace demcal::app {

namespace {
void WriteOrThrow(const std::string& path, const std::string& text) {
  if (path.empty()) return;
  try {
    dem::WriteFileAtomically(path, text);
  } catch (const std::runtime_error&) {
    throw InputError::File(path, 0, "cannot write the output file");
  }
}
}  // namespace

void RegisterDiagnoseBed(CLI::App& app, Common& common, Runner& runner) {
  struct Args {
    std::string manifest = calib::DefaultBedDiagnosisManifestPath();
    std::string out, markdown;
  };
  auto a = std::make_shared<Args>();
  CLI::App* sub = app.add_subcommand(
      "diagnose-bed",
      "bed-level diagnosis (issue 13): U_ms deviation from the measured value per load with its interval, each "
      "candidate's effect, the cause named only when it explains every load");
  sub->add_option("--manifest", a->manifest,
                  "the studies: TOML with [[study]] (candidate, scale, load_g, dir) and [candidate.NAME] tables")
      ->capture_default_str();
  sub->add_option("--out", a->out, "write the JSON result to this file");
  sub->add_option("--markdown", a->markdown, "write the tables (GitHub markdown) to this file");
  sub->callback([&runner, &common, a] {
    runner = [&common, a] {
      const calib::BedDiagnosisManifest m = calib::LoadBedDiagnosisManifest(a->manifest);
      const calib::BedDiagnosis d = calib::DiagnoseBed(m);
      std::fprintf(stderr, "demcal diagnose-bed: %zu studies from %s; primary criterion %s\n", m.studies.size(),
                   m.path.c_str(), d.primary_criterion.c_str());
      std::fprintf(stderr, "  %-24s %-6s %-5s %-9s %-6s %-8s %-9s %-24s %s\n", "candidate", "scale", "load",
                   "criterion", "holds", "U_ms", "measured", "deviation [95 %] (m/s)", "inside");
      for (const auto& v : d.deviations) {
        if (!v.bracketed) {
          std::fprintf(stderr, "  %-24s %-6s %-5d %-9s %-6d not bracketed\n", v.candidate.c_str(), v.scale.c_str(),
                       v.load_g, v.criterion.c_str(), v.n_holds);
          continue;
        }
        std::fprintf(stderr, "  %-24s %-6s %-5d %-9s %-6d %-8.2f %-9.2f %+6.2f [%+6.2f, %+6.2f]   %s\n",
                     v.candidate.c_str(), v.scale.c_str(), v.load_g, v.criterion.c_str(), v.n_holds, v.u_ms_m_s,
                     v.measured_m_s, v.deviation_m_s, v.deviation_low_m_s, v.deviation_high_m_s,
                     v.measured_inside ? "yes" : "NO");
      }
      std::fprintf(stderr, "  candidates (%s criterion, effect = candidate - baseline):\n", d.primary_criterion.c_str());
      for (const auto& v : d.verdicts) {
        std::fprintf(stderr, "  %-24s %-6s %-13s %s\n", v.candidate.c_str(), v.scale.c_str(), v.verdict.c_str(),
                     v.why.c_str());
        for (const auto& f : v.effects)
          if (std::isfinite(f.effect_m_s))
            std::fprintf(stderr, "      %d g: effect %+.2f [%+.2f, %+.2f] m/s%s%s\n", f.load_g, f.effect_m_s,
                         f.effect_low_m_s, f.effect_high_m_s, f.resolved ? ", resolved" : ", not resolved from 0",
                         f.inside_after ? ", measured inside after" : "");
      }
      for (const auto& o : d.quick_minus_full)
        std::fprintf(stderr, "  quick - full, %d g, %s: %+.2f [%+.2f, %+.2f] m/s%s\n", o.load_g, o.criterion.c_str(),
                     o.offset_m_s, o.low_m_s, o.high_m_s, o.resolved ? "" : " (not resolved from 0)");
      for (const auto& t : d.load_trends)
        std::fprintf(stderr, "  load trend %s %s, %d - %d g: %+.1f [%+.1f, %+.1f] points (the paper's CFD-DEM %+.1f)\n",
                     t.candidate.c_str(), t.scale.c_str(), t.light_load_g, t.heavy_load_g, t.trend_points,
                     t.low_points, t.high_points, d.paper_cfd_dem_trend_points);
      for (const auto& c : d.conclusions) std::fprintf(stderr, "  %s\n", c.summary.c_str());
      const nlohmann::json j = calib::ToJson(d, m);
      WriteOrThrow(a->out, j.dump(2) + "\n");
      WriteOrThrow(a->markdown, calib::BedDiagnosisMarkdown(d, m));
      EmitJson(common, j);
      return 0;
    };
  });
}

}  // namespace demcal::app
