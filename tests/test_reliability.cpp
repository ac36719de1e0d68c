// Bad, unlucky or hostile input as a careful user would try it (issue 18 sections 2-7): every
// case is one line on stderr and exit code 2, or the fixed behaviour; nothing torn, nothing
// wrapped, nothing silently ignored.
#include <sys/mount.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <functional>
#include <optional>
#include <fstream>
#include <string>
#include <vector>

#include <caffe2/serialize/inline_container.h>
#include <catch2/catch.hpp>

#include "nlinkrl/torch/actor_tensors.hpp"
#include "nlinkrl/torch/script_policy.hpp"
#include <nlohmann/json.hpp>

#include "cli_run.hpp"
#include "nlinkrl/io/checkpoint_manager.hpp"
#include "nlinkrl/io/policy_file.hpp"
#include "nlinkrl/train/ppo_learner.hpp"
#include "nlinkrl/train/trainer.hpp"
#include "nlinkrl/util/atomic_file.hpp"
#include "nlinkrl/util/dir_lock.hpp"
#include "nlinkrl/util/error.hpp"
#include "nlinkrl/util/toml_integer.hpp"
#include "temp_dir.hpp"

namespace fs = std::filesystem;
using nlinkrl::test::count_lines;
using nlinkrl::test::read_text;
using nlinkrl::test::check_one_line_error;
using nlinkrl::test::run_cli;

namespace {

const std::string kPolicy = std::string(NLINKRL_SOURCE_DIR) + "/models/ppo_1link.pt";

std::vector<std::string> temporaries_in(const std::string& dir) {
  std::vector<std::string> out;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.path().filename().string().find(".tmp.") != std::string::npos) out.push_back(e.path().string());
  return out;
}

std::string progress_without_wall(const std::string& path) {
  // wall_s and steps_per_s (the last two columns) differ between runs; nothing else may.
  std::ifstream in(path);
  std::string line, out;
  while (std::getline(in, line)) {
    auto cut = line.rfind(',');
    cut = cut == std::string::npos ? cut : line.rfind(',', cut - 1);
    out += line.substr(0, cut) + "\n";
  }
  return out;
}

// A copy of a policy file with record `name` replaced (or cut to `keep` bytes).
void rewrite_policy(const std::string& from, const std::string& to, const std::string& name,
                    const std::string* replacement, size_t keep) {
  caffe2::serialize::PyTorchStreamReader reader(from);
  caffe2::serialize::PyTorchStreamWriter writer(to);
  for (const auto& record : reader.getAllRecords()) {
    if (record == "version") continue;  // the writer adds its own
    auto [data, size] = reader.getRecord(record);
    if (record == name && replacement != nullptr) {
      writer.writeRecord(record, replacement->data(), replacement->size());
    } else {
      writer.writeRecord(record, data.get(), record == name ? std::min(keep, size) : size);
    }
  }
  writer.writeEndOfFile();
}

}  // namespace

TEST_CASE("toml_integer: the one rule the config loader and the sweep spec read integers by", "[reliability][limits]") {
  const toml::table t = toml::parse("i = -7\nbig = 4294967297\nf = 1e280\nsmall = 2.0\ns = \"3\"\nb = true\n");
  REQUIRE(nlinkrl::toml_integer(*t.get("i")) == std::optional<std::int64_t>(-7));
  // Anything but a TOML integer is no integer, however whole its value (2.0) or large (1e280).
  for (const char* k : {"f", "small", "s", "b"}) {
    INFO(k);
    CHECK_FALSE(nlinkrl::toml_integer(*t.get(k)).has_value());
    CHECK_THROWS_WITH(nlinkrl::toml_integer_as<int>(*t.get(k), k), std::string(k) + " must be an integer");
  }
  CHECK(nlinkrl::toml_integer_as<int>(*t.get("i"), "i") == -7);
  CHECK(nlinkrl::toml_integer_as<std::int64_t>(*t.get("big"), "big") == 4294967297LL);
  CHECK_THROWS_WITH(nlinkrl::toml_integer_as<int>(*t.get("big"), "big"),
                    "big = 4294967297 is out of range (-2147483648..2147483647)");
  CHECK_THROWS_WITH(nlinkrl::toml_integer_as<unsigned char>(*t.get("i"), "i"), "i = -7 is out of range (0..255)");
}

TEST_CASE("numbers are read into their real type: no wrap, no saturation, seeds exact", "[reliability][limits]") {
  const std::string dir = nlinkrl::test::fresh_dir("rel", "limits", true);
  std::ofstream(dir + "/links.toml") << "[model]\nlinks = 4294967297\n";
  check_one_line_error("train --config " + dir + "/links.toml", "[model] links = 4294967297 is out of range");
  std::ofstream(dir + "/hidden.toml") << "[ppo]\nhidden = 4294967360\n";
  check_one_line_error("train --config " + dir + "/hidden.toml", "[ppo] hidden = 4294967360 is out of range");
  // A float where an integer belongs, too large for any integer (UB in the conversion before).
  std::ofstream(dir + "/float.toml") << "[model]\nlinks = 1e280\n";
  check_one_line_error("train --config " + dir + "/float.toml", "[model] links must be an integer");
  check_one_line_error("train --seed -1", "--seed: '-1' is not a whole number in 0..18446744073709551615");
  check_one_line_error("train --max-steps 99999999999999999999", "--max-steps: '99999999999999999999' is not a whole number");
  check_one_line_error("eval " + kPolicy + " --tests 1e3", "--tests: '1e3' is not a whole number");

  // The largest seed trains and is recorded exactly; its config.toml loads again.
  const std::string run = dir + "/bigseed";
  const auto r = run_cli("train --seed 18446744073709551615 --max-steps 1280 --quiet --out " + run);
  INFO(r.out);
  REQUIRE(r.code == 0);
  const auto config = nlinkrl::TrainConfig::from_toml_file(run + "/config.toml");
  CHECK(config.seed == 18446744073709551615ULL);
  CHECK(nlohmann::json::parse(read_text(run + "/summary.json")).at("seed").get<std::uint64_t>() ==
        18446744073709551615ULL);
}

TEST_CASE("sizes that cannot fit are refused before anything is allocated", "[reliability][limits]") {
  const std::string dir = nlinkrl::test::fresh_dir("rel", "sizes", true);
  check_one_line_error("zone " + kPolicy + " --grid 100000x100000", "above the limit", true);
  check_one_line_error("zone " + kPolicy + " --grid 1000x1001", "1001000 cells is above the limit", true);
  check_one_line_error("zone " + kPolicy + " --tests-per-cell 2147483647", "--tests-per-cell must be in 1..", true);
  check_one_line_error("eval " + kPolicy + " --tests 2147483647", "--tests must be in 1..1000000", true);
  check_one_line_error("train --copies 100000", "copies must be in 1..1024");
  check_one_line_error("train --threads 100000", "--threads must be in 1..256");
  check_one_line_error("zone " + kPolicy + " --threads 100000", "--threads must be in 1..64", true);
  check_one_line_error("train --max-steps 10", "max_steps (10) is below one rollout");
  std::ofstream(dir + "/cases.toml") << "[sweep]\ncases = 100000000000\n";
  check_one_line_error("sweep " + dir + "/cases.toml --dry-run", "is above the limit of 1000000 cells");
  std::ofstream(dir + "/grid.toml") << "[[axis]]\nkey = \"ppo.n_epochs\"\nvalues = { start = 1, stop = 1000, step = 1 }\n"
                                       "[[axis]]\nkey = \"ppo.batch_size\"\nvalues = { start = 2, stop = 2000, step = 1 }\n";
  check_one_line_error("sweep " + dir + "/grid.toml --dry-run", "more than 1000000 cells");
  std::ofstream(dir + "/nan.toml") << "[[axis]]\nkey = \"ppo.gamma\"\nvalues = { start = nan, stop = 1, count = 3 }\n";
  check_one_line_error("sweep " + dir + "/nan.toml --dry-run", "range start and stop must be finite numbers");
  std::ofstream(dir + "/wide.toml") << "[[axis]]\nkey = \"ppo.gamma\"\nvalues = { start = -1e308, stop = 1e308, count = 3 }\n";
  check_one_line_error("sweep " + dir + "/wide.toml --dry-run", "too wide");
}

TEST_CASE("values that would drive a training or a zone to NaN are refused up front", "[reliability][limits]") {
  const std::string dir = nlinkrl::test::fresh_dir("rel", "nan", true);
  std::ofstream(dir + "/lr.toml") << "[ppo]\nlearning_rate = 1e308\n";
  check_one_line_error("train --config " + dir + "/lr.toml", "ppo.learning_rate must be in (0, 1]");
  check_one_line_error("train --cl-values 1e300,1 --cl-decay-steps 1000", "control value 1e+300 must be in 0..1e6");
  check_one_line_error("zone " + kPolicy + " --length-scale 1e300", "length scale must be in 1e-3..1e3");
  check_one_line_error("zone " + kPolicy + " --range phi1=-1e308:1e308", "outside -1e6..1e6", true);
}

TEST_CASE("a training whose loss or weights become non-finite stops with one line", "[reliability][nan]") {
  // The guard behind every bound: the trainer calls it after each update.
  const std::vector<float> good = {0.5f, -1.0f}, bad = {0.5f, std::nanf("")};
  CHECK_NOTHROW(nlinkrl::require_finite_training(1.0, good.data(), good.size(), 1280, 3e-4));
  CHECK_THROWS_WITH(nlinkrl::require_finite_training(std::nan(""), good.data(), good.size(), 2560, 3e-4),
                    Catch::Contains("training diverged at 2560 timesteps: the loss is not finite"));
  CHECK_THROWS_WITH(nlinkrl::require_finite_training(1.0, bad.data(), bad.size(), 3840, 3e-4),
                    Catch::Contains("the network parameters are not finite"));
}

TEST_CASE("flags that conflict with a resumed run are refused, the budget may grow", "[reliability][resume]") {
  const std::string dir = nlinkrl::test::fresh_dir("rel", "resume-flags", false);
  REQUIRE(run_cli("train --max-steps 1280 --quiet --out " + dir).code == 0);
  const std::string config = read_text(dir + "/config.toml");
  for (const std::string flag : {"--seed 3", "--out /tmp/elsewhere", "--substeps 2", "--links 1", "--copies 2"}) {
    const std::string name = flag.substr(0, flag.find(' '));
    check_one_line_error("train --resume " + dir + " " + flag, name + " cannot be given with --resume");
  }
  check_one_line_error("train --resume " + dir + " --config " + dir + "/config.toml", "--config cannot be given");
  CHECK(read_text(dir + "/config.toml") == config);  // untouched by the refused attempts
  const auto r = run_cli("train --resume " + dir + " --max-steps 2560 --quiet");
  INFO(r.out);
  CHECK(r.code == 0);
  CHECK(nlinkrl::TrainConfig::from_toml_file(dir + "/config.toml").max_steps == 2560);
}

TEST_CASE("an unusable newest checkpoint is named and the next one used, the result is the uninterrupted run's",
          "[reliability][resume]") {
  const std::string base = nlinkrl::test::fresh_dir("rel", "resume-fallback", true);
  std::ofstream(base + "/every.toml") << "[run]\ncheckpoint_every = 1\nkeep_checkpoints = 3\n";
  const std::string straight = base + "/straight", resumed = base + "/resumed";
  REQUIRE(run_cli("train --config " + base + "/every.toml --max-steps 5120 --quiet --out " + straight).code == 0);
  REQUIRE(run_cli("train --config " + base + "/every.toml --max-steps 3840 --quiet --out " + resumed).code == 0);
  nlinkrl::CheckpointManager checkpoints(resumed, 3);
  const std::string newest = checkpoints.checkpoint_dir() + "/resume_0000003840.json";
  REQUIRE(fs::exists(newest));
  const std::string good = read_text(newest);

  // Each damage gives a named warning and a fall-back to the checkpoint at 2560 timesteps.
  const std::vector<std::pair<std::string, std::string>> damages = {
      {"episode_steps", "episode_steps is empty"},
      {"episode_starts", "episode_starts and episode_steps differ in size"},
      {"timesteps", "a counter (timesteps, rollouts, evaluations) is negative"},
      {"params", "params are empty or not finite"},
      {"rng_env", "a random-generator state cannot be read"},
  };
  for (const auto& [field, reason] : damages) {
    auto j = nlohmann::json::parse(good);
    // Each field in the state of the component that owns it.
    const std::string owner = field == "timesteps" ? "counters" : field == "params" ? "learner" : "collector";
    if (field == "timesteps") j[owner][field] = -1;
    else if (field == "rng_env") j[owner][field] = "not a generator";
    else j[owner][field] = nlohmann::json::array();
    std::ofstream(newest) << j.dump();
    const std::string copy = base + "/copy_" + field;
    fs::copy(resumed, copy, fs::copy_options::recursive);
    const auto r = run_cli("train --resume " + copy + " --max-steps 5120 --quiet");
    INFO(field << "\n" << r.out);
    CHECK(r.code == 0);
    CHECK_THAT(r.out, Catch::Contains("resume_0000003840.json' is unusable (resume state: " + reason));
    CHECK_THAT(r.out, Catch::Contains("resuming from the older checkpoint"));
    CHECK(progress_without_wall(copy + "/progress.csv") == progress_without_wall(straight + "/progress.csv"));
    CHECK(read_text(copy + "/policy.pt") == read_text(straight + "/policy.pt"));
  }

  // A file that is no JSON, and one of the wrong shape, are named as such.
  std::ofstream(newest) << "{ not json";
  fs::copy(resumed, base + "/copy_text", fs::copy_options::recursive);
  auto r = run_cli("train --resume " + base + "/copy_text --max-steps 5120 --quiet");
  CHECK(r.code == 0);
  CHECK_THAT(r.out, Catch::Contains("is not valid JSON)"));
  std::ofstream(newest) << R"({"format": "nlinkrl-resume", "format_version": 2, "counters": {"timesteps": "many"}})";
  fs::copy(resumed, base + "/copy_shape", fs::copy_options::recursive);
  r = run_cli("train --resume " + base + "/copy_shape --max-steps 5120 --quiet");
  CHECK(r.code == 0);
  CHECK_THAT(r.out, Catch::Contains("resume state timesteps = \"many\" is not a whole number"));

  // With every checkpoint damaged there is nothing to resume: one line, exit 2.
  for (const auto& e : fs::directory_iterator(checkpoints.checkpoint_dir()))
    if (e.path().extension() == ".json") std::ofstream(e.path()) << R"({"format": "nlinkrl-resume"})";
  const auto none = run_cli("train --resume " + resumed + " --max-steps 5120 --quiet");
  INFO(none.out);
  CHECK(none.code == 2);
  CHECK_THAT(none.out, Catch::Contains("nlinkrl: error: no usable checkpoint in"));
}

TEST_CASE("outputs: devices are written through, symlinks kept, stdout errors fail the command",
          "[reliability][atomic]") {
  const std::string dir = nlinkrl::test::fresh_dir("rel", "atomic", true);
  const std::string args = "eval " + kPolicy + " --tests 2 --n-eval 50";
  // A character device stays one.
  REQUIRE(run_cli(args + " --dump-actions /dev/null").code == 0);
  struct stat st {};
  REQUIRE(::stat("/dev/null", &st) == 0);
  CHECK(S_ISCHR(st.st_mode));
  // A symlinked output keeps its link; the file it names receives the content.
  fs::create_symlink(dir + "/target.csv", dir + "/link.csv");
  REQUIRE(run_cli(args + " --dump-actions " + dir + "/link.csv").code == 0);
  CHECK(fs::is_symlink(dir + "/link.csv"));
  CHECK(read_text(dir + "/target.csv").rfind("x,phi1,xdot,phi1dot,force\n", 0) == 0);
  // A FIFO is written to, not replaced by a regular file.
  const std::string fifo = dir + "/fifo";
  REQUIRE(::mkfifo(fifo.c_str(), 0600) == 0);
  const auto r = run_cli(args + " --dump-actions " + fifo + " & cat " + fifo + " > " + dir + "/from_fifo; wait");
  CHECK(read_text(dir + "/from_fifo").rfind("x,phi1,xdot,phi1dot,force\n", 0) == 0);
  REQUIRE(::lstat(fifo.c_str(), &st) == 0);
  CHECK(S_ISFIFO(st.st_mode));
  // Standard output that cannot be written is a failed command.
  const auto full = run_cli(args + " --json 2>&1 >/dev/full", false);
  CHECK(full.code == 2);
  CHECK_THAT(full.out, Catch::Contains("cannot write the standard output: No space left on device"));
  CHECK(temporaries_in(dir).empty());
}

TEST_CASE("a full disk gives one line and no torn files", "[reliability][disk]") {
  if (::geteuid() != 0) {
    WARN("skipped: mounting a small tmpfs needs root");
    return;
  }
  const std::string dir = nlinkrl::test::fresh_dir("rel", "fulldisk", true);
  // 16 KiB: room for a run's config.toml and progress.csv, not for its 22 KiB policy file.
  REQUIRE(::mount("tmpfs", dir.c_str(), "tmpfs", 0, "size=16k") == 0);
  struct Unmount {
    std::string d;
    ~Unmount() { ::umount2(d.c_str(), MNT_DETACH); }
  } unmount{dir};
  check_one_line_error("train --max-steps 1280 --quiet --out " + dir + "/run",
                       "error while writing '" + dir + "/run/checkpoints/policy_0000001280.pt': No space left on device");
  CHECK(temporaries_in(dir).empty());
  CHECK_FALSE(fs::exists(dir + "/run/policy.pt"));
  fs::remove_all(dir + "/run");
  // Full to the last byte: even a 3 KiB LQR policy does not fit.
  std::ofstream(dir + "/fill", std::ios::binary) << std::string(16 * 1024, 'x');
  check_one_line_error("lqr --links 1 --out " + dir + "/lqr.pt", "error while writing '" + dir + "/lqr.pt': No space left on device");
  CHECK(temporaries_in(dir).empty());
  CHECK_FALSE(fs::exists(dir + "/lqr.pt"));
}

TEST_CASE("one folder, one sweep, merge never writes into its input", "[reliability][sweep]") {
  const std::string dir = nlinkrl::test::fresh_dir("rel", "sweeplock", true);
  std::ofstream(dir + "/spec.toml") << "[sweep]\ncases = 1\n[fixed.run]\nmax_steps = 1280\n";
  fs::create_directories(dir + "/out");
  {
    // This process holds the folder, as a still-running first sweep would.
    const nlinkrl::DirectoryLock held(dir + "/out", "sweep");
    const auto r = run_cli("sweep " + dir + "/spec.toml --out " + dir + "/out --quiet");
    INFO(r.out);
    CHECK(r.code == 2);
    CHECK_THAT(r.out, Catch::Contains("is in use by another sweep (pid " + std::to_string(::getpid()) + " on host"));
    CHECK_FALSE(fs::exists(dir + "/out/results.csv"));
  }
  // Released (the holder ended): the sweep runs.
  const auto r = run_cli("sweep " + dir + "/spec.toml --out " + dir + "/out --quiet");
  INFO(r.out);
  CHECK(r.code == 0);
  check_one_line_error("sweep merge " + dir + "/out --out " + dir + "/out", "is one of the input folders");
  check_one_line_error("sweep merge " + dir + "/out --out " + dir + "/out/", "is one of the input folders");
}

TEST_CASE("nothing silently ignored or rewritten", "[reliability][flags]") {
  const std::string dir = nlinkrl::test::fresh_dir("rel", "ignored", true);
  check_one_line_error("eval " + kPolicy + " --required -1", "--required must be in 1..50", true);
  check_one_line_error("zone " + kPolicy + " --grid 5x", "'5x' is not NXxNY", true);
  check_one_line_error("zone " + kPolicy + " --range phi1=-1:1,phi1=-2:2", "'phi1' is given twice", true);
  check_one_line_error("zone " + kPolicy + " --overlay " + kPolicy, "is not a zone.csv", true);
}

TEST_CASE("policy files with truncated records or mistyped metadata are refused on load", "[reliability][policy]") {
  const std::string dir = nlinkrl::test::fresh_dir("rel", "policy", true);
  // The first layer's weights (data/0, 64 x 4 floats) cut to 100 bytes, zip otherwise valid.
  rewrite_policy(kPolicy, dir + "/cut.pt", "data/0", nullptr, 100);
  check_one_line_error("eval " + dir + "/cut.pt", "is truncated: a tensor record holds fewer bytes than its shape needs");
  // The same file unchanged still loads (the check has no false alarm).
  rewrite_policy(kPolicy, dir + "/same.pt", "data/0", nullptr, 1 << 20);
  CHECK(run_cli("eval " + dir + "/same.pt --tests 2 --n-eval 50").code == 0);

  auto meta = nlinkrl::load_script_policy(kPolicy).meta;
  meta["model"]["links"] = 4294967297LL;
  std::string text = meta.dump();
  rewrite_policy(kPolicy, dir + "/wrap.pt", "extra/meta.json", &text, 0);
  check_one_line_error("eval " + dir + "/wrap.pt", "policy metadata model.links = 4294967297 is not a whole number");
  meta["model"]["links"] = 1;
  meta["format"] = 7;
  text = meta.dump();
  rewrite_policy(kPolicy, dir + "/type.pt", "extra/meta.json", &text, 0);
  check_one_line_error("eval " + dir + "/type.pt", "meta.json has a field of the wrong type");
  text = "[1, 2]";
  rewrite_policy(kPolicy, dir + "/array.pt", "extra/meta.json", &text, 0);
  check_one_line_error("eval " + dir + "/array.pt", "meta.json is not a JSON object");
}

TEST_CASE("error lines escape raw bytes, write errors give the system's reason", "[reliability][messages]") {
  const auto r = run_cli("train --config \"$(printf 'bad\\001\\377.toml')\"");
  INFO(r.out);
  CHECK(r.code == 2);
  CHECK(r.out.find('\x01') == std::string::npos);
  CHECK(r.out.find('\xff') == std::string::npos);
  CHECK_THAT(r.out, Catch::Contains("\\x01\\xff"));
  // No such directory: the reason is given.
  check_one_line_error("lqr --links 1 --out /nonexistent-dir/lqr.pt", "cannot write '/nonexistent-dir/lqr.pt': No such file or directory");
  // A path that is a directory is named as one.
  const std::string dir = nlinkrl::test::fresh_dir("rel", "messages", true);
  CHECK_THROWS_WITH(nlinkrl::write_file_atomic(dir, std::string("x")), Catch::Contains("it is a directory"));
}

// tests/fuzz/regressions/resume_state: a number no double holds escaped as json::out_of_range.
TEST_CASE("a resume file with a number too large for a double is not valid JSON", "[reliability][resume]") {
  const std::string text = R"({"timesteps": 2.8e71615466650})";
  CHECK_THROWS_AS(nlinkrl::read_resume_state(text, "r.json"), nlinkrl::UserError);
  CHECK_THROWS_WITH(nlinkrl::read_resume_state(text, "r.json"), Catch::Contains("resume file 'r.json' is not valid JSON"));
}

// tests/fuzz/regressions/resume_state: a counter that is a float, or a whole number its type
// cannot hold, would have been converted (undefined for 1e300) or wrapped.
TEST_CASE("a resume file whose counters are not whole numbers of their type is refused", "[reliability][resume]") {
  for (const char* text : {R"({"format": "nlinkrl-resume", "format_version": 2, "counters": {"timesteps": 1e300}})",
                           R"({"format": "nlinkrl-resume", "format_version": 2, "counters": {"timesteps": 0,
                               "rollouts": 4294967297}})"}) {
    INFO(text);
    CHECK_THROWS_WITH(nlinkrl::read_resume_state(text, "r.json"), Catch::Contains("is not a whole number"));
  }
}

// Issue 38 class 11: every metadata field is checked for its type, its range and its agreement
// with the rest of the file (the model, the state names, the tensors). A few instances here
// name the reason; tests/regressions/policy_meta holds the corpus (each a whole meta.json).
TEST_CASE("policy metadata: every field's type, range and agreement with the file", "[reliability][policy][meta]") {
  const std::string dir = nlinkrl::test::fresh_dir("rel", "meta", true);
  const auto base = nlinkrl::load_script_policy(kPolicy).meta;
  int k = 0;
  const auto with = [&](const std::function<void(nlohmann::json&)>& edit, const std::string& expected) {
    auto meta = base;
    edit(meta);
    const std::string text = meta.dump(), file = dir + "/m" + std::to_string(k++) + ".pt";
    rewrite_policy(kPolicy, file, "extra/meta.json", &text, 0);
    INFO(text);
    check_one_line_error("eval " + file + " --tests 2 --n-eval 50", expected);
  };
  with([](auto& m) { m["links"] = 0; }, "links = 0 but model.links = 1");
  with([](auto& m) { m["links"] = "1"; }, "meta.json links = \"1\" is not a whole number");
  with([](auto& m) { m["links"] = 1.5; m["model"]["links"] = 1.5; }, "model.links = 1.5 is not a whole number");
  with([](auto& m) { m["links"] = 0; m["model"]["links"] = 0; }, "links must be in 1..64, got 0");
  with([](auto& m) { m["seed"] = -1; }, "meta.json seed = -1 is not a whole number");
  with([](auto& m) { m["seed"] = "abc"; }, "meta.json seed = \"abc\" is not a whole number");
  with([](auto& m) { m["timesteps"] = -5; }, "meta.json timesteps = -5 is not a whole number");
  with([](auto& m) { m["format_version"] = 0; }, "has format version 0 (versions start at 1)");
  with([](auto& m) { m["format_version"] = 2; }, "format_version 2 does not fit its model");
  with([](auto& m) { m["model"]["friction_law"] = "linear"; }, "format_version 1 does not fit its model");
  with([](auto& m) { m["state_names"] = {"x", "phi1", "xdot"}; }, "state_names is not the 4 names of a 1-link state");
  with([](auto& m) { m["kind"] = "torchscript"; }, "kind 'torchscript' is not ppo or lqr");
  with([](auto& m) { m["action"] = "bang-bang"; }, "action 'bang-bang' is not continuous or discrete");
  with([](auto& m) { m["model"]["dt"] = 1e308; }, "dt must be > 0 and at most 1e3 s");
  with([](auto& m) { m["model"]["gravity"] = 1e308; }, "gravity must be >= 0 and at most 1e3");
  with([](auto& m) { m["task"]["x_init"] = 1e308; }, "x_init must be >= 0 and at most 10");
  with([](auto& m) { m["task"]["chi_x"] = 1e308; }, "chi_x must be > 0 and at most 1e3");
  with([](auto& m) { m["model"]["spring"] = 1; }, "has model.spring, which this nlinkrl does not know");
  with([](auto& m) { m["model"]["link_inertia"] = 2; m["format_version"] = 2; },
       "link inertia factor must be in [0.25, 1]");
  with([](auto& m) { m["model"]["link_inertia"] = 1.0 / 3; }, "format_version 1 does not fit its model");
  // Consistent metadata for 2 links on a 1-link network: the tensors disagree.
  with([](auto& m) {
    m["links"] = 2;
    m["model"]["links"] = 2;
    m["state_names"] = {"x", "phi1", "phi2", "xdot", "phi1dot", "phi2dot"};
  }, "does not map [B, 6] states to [B, 1] forces");
  // The paper's link inertia stated explicitly (as newer writers may) is accepted, and the
  // unchanged metadata still loads: the checks have no false alarm.
  for (const bool inertia : {false, true}) {
    auto meta = base;
    if (inertia) meta["model"]["link_inertia"] = 0.5;
    const std::string text = meta.dump(), file = dir + "/ok.pt";
    rewrite_policy(kPolicy, file, "extra/meta.json", &text, 0);
    const auto r = run_cli("eval " + file + " --tests 2 --n-eval 50");
    INFO(r.out);
    CHECK(r.code == 0);
  }
}

// Issue 38's regression corpus: every file of tests/regressions/policy_meta is a meta.json that
// a policy file must be refused for (exit 2, one line); policy_meta_ok holds ones to accept.
TEST_CASE("regression corpus: policy metadata", "[reliability][policy][meta][corpus]") {
  const std::string dir = nlinkrl::test::fresh_dir("rel", "meta_corpus", true);
  const fs::path root = fs::path(NLINKRL_SOURCE_DIR) / "tests" / "regressions";
  int refused = 0;
  for (const auto* sub : {"policy_meta", "policy_meta_ok"}) {
    for (const auto& e : fs::directory_iterator(root / sub)) {
      const std::string text = read_text(e.path().string()), file = dir + "/p.pt";
      rewrite_policy(kPolicy, file, "extra/meta.json", &text, 0);
      INFO(e.path().string());
      if (std::string(sub) == "policy_meta") {
        check_one_line_error("eval " + file + " --tests 2 --n-eval 50", "policy");
        ++refused;
      } else {
        CHECK(run_cli("eval " + file + " --tests 2 --n-eval 50").code == 0);
      }
    }
  }
  CHECK(refused >= 30);  // the corpus is there (an empty folder would pass nothing)
}
