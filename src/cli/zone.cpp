// nlinkrl zone: stability zones (paper 3.1-3.2, Figs. 5-6) of a policy file: a grid over two
// state components, tests_per_cell tests of the 2.3 protocol per cell; CSV + JSON + PNG.
#include <cmath>
#include <fstream>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <memory>
#include <sstream>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "commands.hpp"
#include "nlinkrl/eval/stability_zone.hpp"
#include "nlinkrl/eval/zone_report.hpp"
#include "nlinkrl/io/policy_controller.hpp"
#include "nlinkrl/io/policy_file.hpp"
#include "nlinkrl/util/threads.hpp"
#include "nlinkrl/util/atomic_file.hpp"
#include "nlinkrl/util/error.hpp"
#include "nlinkrl/util/parse.hpp"
#include "nlinkrl/util/read_file.hpp"
#include "nlinkrl/util/same_file.hpp"

namespace nlinkrl::cli {
namespace {

namespace fs = std::filesystem;

struct ZoneFlags {
  std::string policy, axes, ranges, grid = "41x41", out = "zone", overlay, plot_script, test_error;
  int tests_per_cell = 100, threads = 2, n_eval = EvalProtocol{}.n_eval, batch = 4096;
  std::uint64_t seed = 1;
  double x_init = 0;
  ModelOptions model;
  SensorFlags sensor;
  bool no_plot = false, torchscript = false;
};

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, sep)) out.push_back(item);
  return out;
}

// Caps that keep a zone within memory and a human lifetime: a million cells, a million
// tests per cell, 10^7 steps per test (each a stated limit, not an allocation failure).
constexpr int kMaxGridSide = 10000;
constexpr long kMaxCells = 1000000;
constexpr int kMaxTestsPerCell = 1000000;

void parse_grid(const std::string& g, int& nx, int& ny) {
  auto cells = [&](const std::string& t) {
    const double v = parse_double(t, "--grid");
    if (v < 1 || v != std::floor(v))
      throw UserError(fmt::format("--grid: '{}' is not a positive whole number of cells", t));
    if (v > kMaxGridSide)
      throw UserError(fmt::format("--grid: {} cells on one side is above the limit of {}", t, kMaxGridSide));
    return static_cast<int>(v);
  };
  const auto x = g.find('x');
  if (x == std::string::npos) {
    nx = ny = cells(g);
  } else if (x == 0 || x + 1 == g.size() || g.find('x', x + 1) != std::string::npos) {
    throw UserError(fmt::format("--grid: '{}' is not NXxNY (e.g. 41x41)", g));
  } else {
    nx = cells(g.substr(0, x));
    ny = cells(g.substr(x + 1));
  }
  if (static_cast<long>(nx) * ny > kMaxCells)
    throw UserError(fmt::format("--grid: {}x{} = {} cells is above the limit of {}", nx, ny,
                                static_cast<long>(nx) * ny, kMaxCells));
}

struct Range {
  double lo, hi;
};

std::map<std::string, Range> parse_ranges(const std::string& text, const PendulumModel& model) {
  std::map<std::string, Range> out;
  if (text.empty()) return out;
  for (const auto& item : split(text, ',')) {
    const auto eq = item.find('=');
    const auto colon = item.find(':', eq == std::string::npos ? 0 : eq);
    if (eq == std::string::npos || colon == std::string::npos)
      throw UserError(fmt::format("--range: '{}' is not NAME=LO:HI", item));
    const std::string name = item.substr(0, eq);
    state_index(model, name);  // names the bad component
    Range r{parse_double(item.substr(eq + 1, colon - eq - 1), "--range " + name),
            parse_double(item.substr(colon + 1), "--range " + name)};
    if (!(r.lo < r.hi)) throw UserError(fmt::format("--range: empty range for {}: {:g}:{:g} (need lo < hi)", name, r.lo, r.hi));
    // A state far outside any threshold is a failed test at once; beyond 1e6 the cell
    // centres themselves lose meaning (and hi - lo overflows near 1e308).
    if (std::fabs(r.lo) > 1e6 || std::fabs(r.hi) > 1e6)
      throw UserError(fmt::format("--range: {} range {:g}:{:g} is outside -1e6..1e6", name, r.lo, r.hi));
    if (!out.emplace(name, r).second) throw UserError(fmt::format("--range: '{}' is given twice", name));
  }
  return out;
}

// The zone.csv to overlay on the map AN x BN: --overlay names a zone.csv or a zone directory
// (with one subdirectory per map when it holds several). Anything else is an error.
std::string overlay_for(const std::string& given, const std::string& an, const std::string& bn) {
  if (given.empty()) return given;
  std::string path = given;
  if (fs::is_directory(path)) {
    const fs::path sub = fs::path(path) / (an + "_" + bn) / "zone.csv";
    path = fs::exists(sub) ? sub.string() : (fs::path(path) / "zone.csv").string();
  }
  if (!fs::exists(path)) throw UserError(fmt::format("--overlay: '{}' does not exist", path));
  try {
    require_regular_input(path);
  } catch (const UserError& e) {
    throw UserError(fmt::format("--overlay: {}", e.what()));
  }
  std::ifstream in(path, std::ios::binary);
  std::string header;
  std::getline(in, header);
  const std::string tail = ",tests,passed,fraction";
  if (header.size() <= tail.size() || header.compare(header.size() - tail.size(), tail.size(), tail) != 0)
    throw UserError(fmt::format("--overlay: '{}' is not a zone.csv (nlinkrl zone's output)", path));
  return path;
}



void check_sizes(const ZoneFlags& f) {
  if (f.threads < 1 || f.threads > 64) throw UserError(fmt::format("--threads must be in 1..64, got {}", f.threads));
  if (f.tests_per_cell < 1 || f.tests_per_cell > kMaxTestsPerCell)
    throw UserError(fmt::format("--tests-per-cell must be in 1..{}, got {}", kMaxTestsPerCell, f.tests_per_cell));
  if (f.n_eval < 1 || f.n_eval > 10000000)
    throw UserError(fmt::format("--n-eval must be in 1..10000000 steps, got {}", f.n_eval));
  if (f.batch < 1 || f.batch > 1000000) throw UserError(fmt::format("--batch must be in 1..1000000, got {}", f.batch));
}

// The maps to draw: --axes, else the paper's for this system; every --range names an axis.
std::vector<std::pair<std::string, std::string>> zone_maps(const ZoneFlags& f, const PendulumModel& model,
                                                           const std::map<std::string, Range>& ranges) {
  std::vector<std::pair<std::string, std::string>> maps;
  if (!f.axes.empty()) {
    const auto a = split(f.axes, ',');
    if (a.size() != 2) throw UserError(fmt::format("--axes: '{}' is not two state names (e.g. phi1,phi2)", f.axes));
    maps.push_back({a[0], a[1]});
  } else {
    maps = default_zone_axes(model.links());
  }
  for (const auto& [name, r] : ranges) {
    bool used = false;
    for (const auto& m : maps) used = used || m.first == name || m.second == name;
    if (!used) throw UserError(fmt::format("--range: '{}' is not an axis of the zone", name));
  }
  return maps;
}

ZoneSpec zone_spec(const ZoneFlags& f, const PendulumModel& model, const std::pair<std::string, std::string>& map,
                   const std::map<std::string, Range>& ranges, int nx, int ny) {
  ZoneSpec spec;
  const std::string names[2] = {map.first, map.second};
  const int cells[2] = {nx, ny};
  for (int i = 0; i < 2; ++i) {
    ZoneAxis& a = spec.axis[i];
    a.name = names[i];
    a.index = state_index(model, a.name);
    const auto it = ranges.find(a.name);
    const double h = default_zone_half_range(model, a.name);
    a.lo = it != ranges.end() ? it->second.lo : -h;
    a.hi = it != ranges.end() ? it->second.hi : h;
    a.cells = cells[i];
  }
  spec.tests_per_cell = f.tests_per_cell;
  spec.seed = f.seed;
  spec.protocol = EvalProtocol::of(model);
  spec.protocol.n_eval = f.n_eval;
  spec.protocol.sensor = sensor_from_flags(f.sensor, model.state_dim());
  spec.batch = f.batch;
  validate_zone(model, spec);
  return spec;
}

// zone.png from zone.csv + zone.json; false (with one line on stderr) when it cannot be drawn.
bool plot_zone(const std::string& script, const fs::path& dir, const std::string& overlay) {
  if (script.empty()) {
    fmt::print(stderr, "nlinkrl: error: no zone.png: tools/plot_zone.py not found (zone.csv and zone.json are written)\n");
    return false;
  }
  std::vector<std::string> args{(dir / "zone.csv").string(), "--json", (dir / "zone.json").string(), "--out",
                                (dir / "zone.png").string()};
  if (!overlay.empty()) args.insert(args.end(), {"--overlay", overlay});
  const ScriptResult plot = run_python_script(script, args);
  // Its output is shown only on success: a failure's traceback is not for stdout, its last
  // line is the error below.
  if (plot.exit_code == 0) {
    std::fwrite(plot.output.data(), 1, plot.output.size(), stdout);
    return true;
  }
  fmt::print(stderr, "nlinkrl: error: no zone.png: {} (zone.csv and zone.json are written)\n", plot.error_line(script));
  return false;
}

// One controller per thread (own scratch; own copy of the module on the TorchScript path).
struct ZoneControllers {
  std::vector<std::unique_ptr<Controller>> owned;
  std::vector<Controller*> raw;
  std::string forward_path;
};
ZoneControllers zone_controllers(const LoadedPolicy& loaded, const ZoneFlags& f) {
  ZoneControllers c;
  const ForwardPath want = f.torchscript ? ForwardPath::kTorchScript : ForwardPath::kFast;
  for (int t = 0; t < f.threads; ++t) {
    PolicyController pc = make_policy_controller(loaded, want, t > 0);
    if (t == 0) c.forward_path = pc.description;
    c.owned.push_back(std::move(pc.controller));
    c.raw.push_back(c.owned.back().get());
  }
  return c;
}

int run_zone_cmd(const ZoneFlags& f, const CLI::App& app) {
  use_threads(1);
  LoadedPolicy loaded = load_policy(f.policy);
  PolicySystem system = policy_system(loaded.meta, f.model, app);  // its n_test: a cell has --tests-per-cell
  if (app.count("--x-init")) system.task.x_init = f.x_init;
  const PendulumModel model(system.model, system.task);
  check_sizes(f);
  const auto ranges = parse_ranges(f.ranges, model);
  const auto maps = zone_maps(f, model, ranges);
  int nx = 0, ny = 0;
  parse_grid(f.grid, nx, ny);
  const ZoneControllers controllers = zone_controllers(loaded, f);
  const std::string script = f.no_plot ? "" : find_tool_script(f.plot_script, "NLINKRL_PLOT_ZONE", "plot_zone.py");

  // Every map's spec, directory and overlay first: bad input fails before any note or work.
  const TestError criterion = policy_test_error(loaded.meta, f.test_error, app);
  std::vector<std::pair<ZoneSpec, fs::path>> zones;
  for (const auto& map : maps) {
    ZoneSpec spec = zone_spec(f, model, map, ranges, nx, ny);
    spec.protocol.test_error = criterion;
    const fs::path dir = maps.size() == 1 ? fs::path(f.out) : fs::path(f.out) / (map.first + "_" + map.second);
    std::error_code ec;
    fs::create_directories(dir, ec);
    if (ec) throw UserError(fmt::format("--out: cannot create directory '{}'", dir.string()));
    zones.emplace_back(spec, dir);
  }
  for (auto& [spec, dir] : zones) {
    const std::string overlay = overlay_for(f.overlay, spec.axis[0].name, spec.axis[1].name);
    refuse_output_overwriting({{"the policy", f.policy}, {"--overlay", overlay}, {"--plot-script", f.plot_script}},
                              {{"--out", (dir / "zone.csv").string()},
                               {"--out", (dir / "zone.json").string()},
                               {"--out", (dir / "zone.png").string()}});
  }

  bool plot_failed = false;  // every map is still computed and written
  for (auto& [spec, dir] : zones) {
    const std::string& an = spec.axis[0].name;
    const std::string& bn = spec.axis[1].name;
    fmt::print("zone {} x {} of {} ({}): {}x{} cells, {} tests each, test_error = {}, {} thread(s)\n", an, bn,
               f.policy, model.describe(), nx, ny, spec.tests_per_cell, test_error_name(criterion),
               controllers.raw.size());
    fmt::print("  {}\n", controllers.forward_path);
    if (spec.protocol.sensor.active())
      fmt::print("  sensors and actuator: {}\n", spec.protocol.sensor.describe(model.dt()));
    std::fflush(stdout);
    const ZoneResult r = run_zone(model, spec, controllers.raw);
    write_file_atomic((dir / "zone.csv").string(), zone_csv(spec, r));
    ZoneSource source;
    source.policy = f.policy;
    source.kind = loaded.meta.value("kind", "");
    source.title = fmt::format("{} {} policy: {}", model.describe(), loaded.meta.value("kind", "?"),
                               fs::path(f.policy).filename().string());
    source.forward = controllers.forward_path;
    source.overlay = overlay_for(f.overlay, an, bn);
    source.threads = controllers.raw.size();
    write_file_atomic((dir / "zone.json").string(), zone_json(model, spec, r, source).dump(2) + "\n");
    fmt::print("  {}: area(fraction >= {:g}) = {:.4g} {}*{} ({} cells), {:.1f} s, {:.3g} test-steps/s\n",
               dir.string(), kZoneThreshold, zone_area(spec, r), state_unit(an), state_unit(bn), zone_cells(r),
               r.wall_seconds, r.test_steps / std::max(r.wall_seconds, 1e-9));
    if (!f.no_plot && !plot_zone(script, dir, source.overlay)) plot_failed = true;
  }
  return plot_failed ? 2 : 0;
}

}  // namespace

void add_zone(CLI::App& root, Runner& run) {
  auto f = std::make_shared<ZoneFlags>();
  auto* app = root.add_subcommand("zone", "stability zone of a policy file: success fraction on a 2-D grid of states");
  app->add_option("policy", f->policy, "TorchScript policy file (policy.pt, lqr.pt)")->required();
  app->add_option("--axes", f->axes,
                  "two state components, e.g. phi1,phi1dot (default: phi1,phi1dot for 1 link, phi1,phi2 for "
                  "2 links, both phi1,phi2 and phi2,phi3 for 3+ links)");
  app->add_option("--range", f->ranges, "axis ranges NAME=LO:HI[,NAME=LO:HI] (default per system)");
  app->add_option("--grid", f->grid, "cells NXxNY")->capture_default_str();
  app->add_option("--tests-per-cell", f->tests_per_cell, "randomised tests per cell")->capture_default_str();
  app->add_option("--seed", f->seed, "seed of the tests' initial states")->capture_default_str();
  app->add_option("--out", f->out, "output directory (zone.csv, zone.json, zone.png; one subdirectory "
                                   "AX_AY per map when there are two)")->capture_default_str();
  app->add_option("--overlay", f->overlay, "other zone.csv (or its directory) whose 0.9 contour is drawn on top");
  app->add_option("--threads", f->threads, "worker threads (one LibTorch thread and one policy copy each)")
      ->capture_default_str();
  app->add_option("--n-eval", f->n_eval, "steps per test")->capture_default_str();
  app->add_option("--x-init", f->x_init, "other components uniform in +-x_init (default from the policy)");
  add_test_error_option(*app, f->test_error, "(default: the policy's)");
  app->add_option("--batch", f->batch, "tests simulated together per thread")->capture_default_str();
  app->add_option("--plot-script", f->plot_script, "plotting script (default tools/plot_zone.py)");
  app->add_flag("--no-plot", f->no_plot, "write only zone.csv and zone.json")  // nothing to draw on or with
      ->excludes(app->get_option("--overlay"))
      ->excludes(app->get_option("--plot-script"));
  app->add_flag("--torchscript", f->torchscript,
                "run the TorchScript module even for nlinkrl policy files (slower; for checks)");
  add_model_options(*app, f->model, false);
  add_sensor_options(*app, f->sensor);
  app->callback([f, app, &run] { run = [f, app] { return run_zone_cmd(*f, *app); }; });
}

}  // namespace nlinkrl::cli
