// nlinkrl animate: a GIF or MP4 of a controller (or a given force) balancing the pendulum.
// This side simulates and judges (the same batch, controller and TestJudge as `eval`); the
// picture is drawn by tools/animate.py (matplotlib), found and called as `zone` calls its
// plot script, from a trajectory CSV and a JSON of what to draw.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <optional>
#include <unistd.h>
#include <sys/wait.h>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "commands.hpp"
#include "nlinkrl/env/pendulum_batch.hpp"
#include "nlinkrl/eval/test_judge.hpp"
#include "nlinkrl/io/policy_controller.hpp"
#include "nlinkrl/io/policy_file.hpp"
#include "nlinkrl/util/threads.hpp"
#include "nlinkrl/util/atomic_file.hpp"
#include "nlinkrl/util/error.hpp"
#include "nlinkrl/util/parse.hpp"
#include "nlinkrl/util/same_file.hpp"

namespace nlinkrl::cli {
namespace {

namespace fs = std::filesystem;

struct AnimateFlags {
  std::string policy, compare, out, state, force_csv, trajectory, layout = "beside", script, test_error, title;
  double seconds = 10, fps = 25, force = 0;
  std::uint64_t seed = 12345;
  ModelOptions model;
  SensorFlags sensor;
};

// Caps: a frame is drawn by matplotlib in ~20-50 ms, so 30 000 frames is already ~20 min.
constexpr double kMaxSeconds = 600;
constexpr double kMaxFps = 100;
constexpr long kMaxFrames = 30000;

struct Run {
  std::string label;
  Eigen::MatrixXd states;  // (steps + 1) x D
  Eigen::VectorXd forces;  // steps + 1: force applied from row k to k + 1 (last: the one it would apply next)
  TestRecord record;
};

// The trajectory as `simulate` prints it plus the force column, at full precision.
std::string trajectory_csv(const PendulumModel& model, const Run& run) {
  std::string out = "t";
  for (const auto& n : model.state_names()) out += "," + n;
  out += ",force\n";
  for (int k = 0; k < run.states.rows(); ++k) {
    out += fmt::format("{:.10g}", k * model.dt());
    for (int i = 0; i < run.states.cols(); ++i) out += fmt::format(",{:.17g}", run.states(k, i));
    out += fmt::format(",{:.17g}\n", run.forces[k]);
  }
  return out;
}

// Integrates `steps` steps from s0 under the controller (or the given forces) and judges the
// run as one test of paper 2.3 with n_eval = steps. With protocol.sensor set, the controller
// sees the observed state (test 1's noise of `eval --seed noise_seed`) and the forces pass
// through the delay and the actuator; the recorded force is the applied one.
Run simulate_run(const PendulumModel& model, const Eigen::RowVectorXd& s0, int steps, Controller* controller,
                 const std::vector<double>& given, const EvalProtocol& protocol, std::uint64_t noise_seed) {
  Run r;
  const int d = model.state_dim();
  PendulumBatch batch(model, 1);
  batch.states().row(0) = s0;
  r.states.resize(steps + 1, d);
  r.forces.resize(steps + 1);
  const TestJudge judge(protocol, d);
  const bool sensed = protocol.sensor.active();
  SensorActuatorBatch sensor(protocol.sensor, d, 1, model.dt());
  sensor.start(0, noise_seed, 0);
  Eigen::VectorXd f(1);
  for (int k = 0; k <= steps; ++k) {
    r.states.row(k) = batch.states().row(0);
    if (controller) controller->forces(sensed ? sensor.observe(batch.states()) : batch.states(), f);
    else f[0] = given[std::min<size_t>(k, given.size() - 1)];
    if (sensed) f[0] = sensor.actuate(f)[0];
    r.forces[k] = f[0];
    if (k == steps) break;
    batch.integrate(f.data());
    for (int i = 0; i < d; ++i)
      if (!std::isfinite(batch.states()(0, i)))
        throw UserError(fmt::format("state became non-finite at t = {:g} s (step {})", (k + 1) * model.dt(), k + 1));
    judge.judge(batch.states(), 0, r.record);
  }
  return r;
}



// The flags that need no policy or model; returns the number of frames.
long check_flags(const AnimateFlags& f, const CLI::App& app) {
  const std::string ext = fs::path(f.out).extension().string();
  if (ext != ".gif" && ext != ".mp4")
    throw UserError(fmt::format("--out: '{}' must end in .gif or .mp4", f.out));
  if (!(f.seconds > 0 && f.seconds <= kMaxSeconds))
    throw UserError(fmt::format("--seconds must be in (0, {:g}], got {:g}", kMaxSeconds, f.seconds));
  if (!(f.fps >= 1 && f.fps <= kMaxFps))
    throw UserError(fmt::format("--fps must be in 1..{:g}, got {:g}", kMaxFps, f.fps));
  const double frames_exact = f.seconds * f.fps;
  const long frames = std::lround(frames_exact);
  if (std::fabs(frames_exact - frames) > 1e-9 * frames_exact || frames < 1)
    throw UserError(fmt::format("--seconds x --fps must be a whole number of frames, got {:g}", frames_exact));
  if (frames > kMaxFrames)
    throw UserError(fmt::format("--seconds x --fps = {} frames is above the limit of {}", frames, kMaxFrames));
  if (!f.policy.empty() && (app.count("--force") || !f.force_csv.empty()))
    throw UserError("--force and --force-csv animate a motion without a policy: give one or the other");
  if (f.policy.empty() && !app.count("--force") && f.force_csv.empty())
    throw UserError("animate needs a POLICY.pt, or --force / --force-csv for a motion without control");
  if (f.policy.empty() && !f.compare.empty()) throw UserError("--compare needs a POLICY.pt to compare with");
  if (!f.policy.empty() && app.count("--links"))
    throw UserError("--links applies only without a policy (the policy's system is used)");
  if (!std::isfinite(f.force)) throw UserError(fmt::format("--force must be finite, got {:g}", f.force));
  // Without a policy nothing observes the state; the actuator still carries the given forces.
  if (f.policy.empty())
    for (const char* name : {"--obs-noise", "--obs-quantum"})
      if (app.count(name)) throw UserError(fmt::format("{} applies only with a policy (nothing observes the state)", name));

  return frames;
}

// The forces of a motion without a policy: --force-csv (at least `steps`), else --force held.
std::vector<double> given_forces(const AnimateFlags& f, int steps) {
  std::vector<double> given;
  if (!f.force_csv.empty()) {
    given = read_number_lines(f.force_csv, "--force-csv");
    if (static_cast<int>(given.size()) < steps)
      throw UserError(fmt::format("--force-csv: '{}' has {} forces but --seconds {:g} needs {}", f.force_csv,
                                  given.size(), f.seconds, steps));
    for (double v : given)
      if (!std::isfinite(v)) throw UserError(fmt::format("--force-csv: '{}' has a non-finite force", f.force_csv));
  } else if (f.policy.empty()) {
    given.assign(1, f.force);
  }

  return given;
}

// The initial state: --state, else test 1 of `eval --seed S` (the same seeded batch).
Eigen::RowVectorXd initial_state(const AnimateFlags& f, const PendulumModel& model) {
  const int d = model.state_dim();
  Eigen::RowVectorXd s0(d);
  if (!f.state.empty()) {
    const auto v = parse_double_list(f.state, "--state");
    if (static_cast<int>(v.size()) != d)
      throw UserError(fmt::format("--state needs {} values (x, phi1..phi{}, xdot, phi1dot..phi{}dot) for {} links, got {}",
                                  d, model.links(), model.links(), model.links(), v.size()));
    for (int i = 0; i < d; ++i) {
      if (!std::isfinite(v[i])) throw UserError("--state values must be finite");
      s0[i] = v[i];
    }
  } else {
    PendulumBatch tests(model, 1, f.seed);
    tests.reset_all();
    s0 = tests.states().row(0);
  }
  return s0;
}

// What the script draws: the geometry, the limits, and per run its verdict and its CSV,
// written to TMP.<i>.csv (each name added to `temps`).
nlohmann::json drawing_spec(const AnimateFlags& f, const PendulumModel& model, const EvalProtocol& protocol,
                            long frames, int steps, const std::vector<Run>& runs, const std::string& tmp,
                            std::vector<std::string>& temps) {
  const TaskParams& task = model.task();
  nlohmann::json spec = {
      {"system", model.describe()},
      {"links", model.links()},
      {"lengths", nlohmann::json::array()},
      {"dt", model.dt()},
      {"force_max", task.force_max},
      {"chi_x", task.chi_x},
      {"chi_phi", task.chi_phi},
      {"max_test_error", task.max_test_error},
      {"test_error", test_error_name(protocol.test_error)},
      {"seconds", f.seconds},
      {"fps", f.fps},
      {"frames", frames},
      {"layout", f.layout},
      {"title", f.title},
      {"runs", nlohmann::json::array()},
  };
  for (const auto& l : model.link_params()) spec["lengths"].push_back(l.length);
  for (size_t i = 0; i < runs.size(); ++i) {
    const Run& r = runs[i];
    const std::string csv_path = tmp + fmt::format(".{}.csv", i);
    temps.push_back(csv_path);
    write_file_atomic(csv_path, trajectory_csv(model, r));
    const bool pass = !r.record.failed && r.record.steps >= steps;
    spec["runs"].push_back({{"label", r.label},
                            {"csv", csv_path},
                            {"error", std::isfinite(r.record.error) ? nlohmann::json(r.record.error) : nlohmann::json(nullptr)},
                            {"blew_up", r.record.blew_up},
                            {"pass", pass}});
  }
  return spec;
}

// The policy's run (or the given forces'), then --compare's, from the same initial state.
std::vector<Run> simulate_runs(const AnimateFlags& f, const PendulumModel& model, const Eigen::RowVectorXd& s0,
                               int steps, const std::vector<double>& given, const EvalProtocol& protocol,
                               const std::optional<LoadedPolicy>& loaded, const std::optional<LoadedPolicy>& other) {
  std::vector<Run> runs;
  if (loaded) {
    PolicyController pc = make_policy_controller(*loaded, ForwardPath::kFast);
    runs.push_back(simulate_run(model, s0, steps, pc.controller.get(), given, protocol, f.seed));
    runs.back().label = fmt::format("{} ({})", fs::path(f.policy).filename().string(), loaded->meta.value("kind", "?"));
  } else {
    runs.push_back(simulate_run(model, s0, steps, nullptr, given, protocol, f.seed));
    runs.back().label = f.force_csv.empty() ? fmt::format("force {:g} N", f.force) : "forces from " + fs::path(f.force_csv).filename().string();
  }
  if (other) {
    PolicyController pc = make_policy_controller(*other, ForwardPath::kFast);
    runs.push_back(simulate_run(model, s0, steps, pc.controller.get(), given, protocol, f.seed));
    runs.back().label = fmt::format("{} ({})", fs::path(f.compare).filename().string(), other->meta.value("kind", "?"));
  }
  return runs;
}

int run_animate(const AnimateFlags& f, const CLI::App& app) {
  use_threads(1);
  const long frames = check_flags(f, app);
  refuse_output_overwriting({{"the policy", f.policy}, {"--compare", f.compare}, {"--force-csv", f.force_csv},
                             {"--script", f.script}},
                            {{"--out", f.out}, {"--trajectory", f.trajectory}});

  std::optional<LoadedPolicy> loaded, other;
  ModelOptions mo = f.model;
  TaskParams task;
  if (!f.policy.empty()) {
    loaded = load_policy(f.policy);
    const PolicySystem system = policy_system(loaded->meta, f.model, app);
    mo = system.model;
    task = system.task;
  } else {
    reject_ignored_model_flags(mo, app);
    task = PendulumModel(mo).task();  // validates the flags first; the task's defaults for N links
  }
  const PendulumModel model(mo, task);
  if (!f.compare.empty()) {
    other = load_policy(f.compare);
    try {
      require_links(*other, model.links());
    } catch (const UserError& e) {
      throw UserError(fmt::format("--compare: {}", e.what()));
    }
  }
  const double steps_exact = f.seconds / model.dt();
  const int steps = static_cast<int>(std::ceil(steps_exact - 1e-9));
  if (steps < 4) throw UserError(fmt::format("--seconds {:g} is under 4 steps of {:g} s", f.seconds, model.dt()));

  const std::vector<double> given = given_forces(f, steps);
  const Eigen::RowVectorXd s0 = initial_state(f, model);

  const std::string script = find_tool_script(f.script, "NLINKRL_ANIMATE_SCRIPT", "animate.py");
  if (script.empty()) throw UserError("tools/animate.py not found (give --script or NLINKRL_ANIMATE_SCRIPT)");
  if (!fs::is_regular_file(script)) throw UserError(fmt::format("--script: '{}' is not a file", script));
  const fs::path out_dir = fs::absolute(fs::path(f.out)).parent_path();
  if (!fs::is_directory(out_dir)) throw UserError(fmt::format("--out: directory '{}' does not exist", out_dir.string()));

  EvalProtocol protocol = EvalProtocol::of(model);
  protocol.n_eval = steps;
  protocol.sensor = sensor_from_flags(f.sensor, model.state_dim());
  protocol.test_error = loaded ? policy_test_error(loaded->meta, f.test_error, app)
                               : (app.count("--test-error") ? parse_test_error(f.test_error, "--test-error")
                                                            : TestError::kPositions);
  const std::vector<Run> runs = simulate_runs(f, model, s0, steps, given, protocol, loaded, other);

  // The script's inputs beside the output, under a temporary name removed on every way out:
  // here by the guard, on SIGINT/SIGTERM/SIGHUP by run_python_script, and after a SIGKILL by
  // the next animate into this folder (the name holds the dead process's id).
  const std::string name = fs::path(f.out).filename().string();
  remove_stale_temporaries(out_dir.string(), fmt::format(".{}.animate-", name), true);
  const std::string tmp = (out_dir / fmt::format(".{}.animate-{}", name, ::getpid())).string();
  struct Temporaries {
    std::vector<std::string> paths;
    ~Temporaries() {
      for (const auto& t : paths) std::remove(t.c_str());
    }
  } temps;
  temps.paths = {tmp + ".json", tmp + ".render"};  // .render: what the script writes before its rename
  nlohmann::json spec = drawing_spec(f, model, protocol, frames, steps, runs, tmp, temps.paths);
  spec["tmp"] = tmp + ".render";
  if (!f.trajectory.empty()) write_file_atomic(f.trajectory, trajectory_csv(model, runs[0]));
  const std::string json_path = tmp + ".json";
  write_file_atomic(json_path, spec.dump(2) + "\n");

  const auto t0 = std::chrono::steady_clock::now();
  // The script's output is shown only when it fails, as the error's one line (its last).
  const ScriptResult r = run_python_script(script, {json_path, "--out", f.out}, temps.paths);
  if (r.exit_code != 0) throw UserError(r.error_line(script));
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::error_code ec;
  const auto bytes = fs::file_size(f.out, ec);
  fmt::print("{}: {} frames ({:g} s at {:g} fps), {}{}, rendered in {:.1f} s, {} bytes\n", f.out, frames, f.seconds,
             f.fps, model.describe(), runs.size() > 1 ? " (" + f.layout + ")" : "", wall, ec ? 0 : bytes);
  for (const Run& r : runs)
    fmt::print("  {}: e = {} ({}, chi_test = {:g}): {}\n", r.label,
               r.record.blew_up ? std::string("blew up") : fmt::format("{:.6g}", r.record.error),
               test_error_name(protocol.test_error), task.max_test_error,
               !r.record.failed && r.record.steps >= steps ? "pass" : "FAIL");
  return 0;
}

}  // namespace

void add_animate(CLI::App& root, Runner& run) {
  auto f = std::make_shared<AnimateFlags>();
  auto* app = root.add_subcommand("animate", "a GIF or MP4 of a policy (or a given force) on the pendulum");
  app->add_option("policy", f->policy, "TorchScript policy file (policy.pt, lqr.pt); omit with --force/--force-csv");
  app->add_option("--out", f->out, "output file: .gif (Pillow) or .mp4 (ffmpeg)")->required();
  app->add_option("--state", f->state,
                  "initial state x,phi1..phiN,xdot,phi1dot..phiNdot (default: test 1 of `eval --seed`); "
                  "write --state=-0.1,... for a leading minus");
  // A flag another choice makes meaningless is declared so (needs / excludes): CLI11 refuses
  // it in one line at parse time instead of ignoring it (issue 38 class 10).
  app->add_option("--seed", f->seed, "seed of the random test state when --state is not given")
      ->capture_default_str()
      ->excludes(app->get_option("--state"));
  app->add_option("--seconds", f->seconds, "simulated (and shown) time [s]")->capture_default_str();
  app->add_option("--fps", f->fps, "frames per second; seconds x fps frames")->capture_default_str();
  app->add_option("--compare", f->compare, "second policy file (e.g. an LQR) from the same state");
  app->add_option("--layout", f->layout, "with --compare: beside | overlay")
      ->capture_default_str()
      ->check(CLI::IsMember({"beside", "overlay"}))
      ->needs(app->get_option("--compare"));
  app->add_option("--force", f->force, "constant cart force [N], without a policy");
  app->add_option("--force-csv", f->force_csv, "one force [N] per line per 0.02 s step, without a policy")
      ->excludes(app->get_option("--force"));
  app->add_option("--trajectory", f->trajectory, "also write the policy's trajectory (t, state, force) as CSV");
  add_test_error_option(*app, f->test_error, "(default: the policy's)");
  app->add_option("--title", f->title, "title above the picture (default: the system)");
  app->add_option("--script", f->script, "drawing script (default tools/animate.py)");
  add_model_options(*app, f->model, true);
  add_sensor_options(*app, f->sensor);
  app->callback([f, app, &run] { run = [f, app] { return run_animate(*f, *app); }; });
}

}  // namespace nlinkrl::cli
