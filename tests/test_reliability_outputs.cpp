// Issue 38 class 4: what the drawing scripts write (tools/animate.py's GIF/MP4, tools/plot_zone.py's
// zone.png) follows the C++ writer's rules (docs/reliability.md "Files", tools/atomic_output.py):
// a temporary beside the target renamed over it, a symlink kept and its file replaced, a device
// written through (/dev/full: exit 2, one line), a directory refused, no temporary left.
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <catch2/catch.hpp>

#include "cli_run.hpp"
#include "temp_dir.hpp"

namespace fs = std::filesystem;
using nlinkrl::test::count_lines;
using nlinkrl::test::read_text;
using nlinkrl::test::check_one_line_error;
using nlinkrl::test::run_cli;

namespace {

const std::string kOutPolicy = std::string(NLINKRL_SOURCE_DIR) + "/models/ppo_1link.pt";

// Names in `dir` (recursively) that look like a temporary: NAME.tmp.PID, .NAME.animate-PID.*.
std::vector<std::string> outputs_temporaries(const std::string& dir) {
  std::vector<std::string> out;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    const std::string name = e.path().filename().string();
    if (name.find(".tmp.") != std::string::npos || name.find(".animate-") != std::string::npos ||
        name.find(".nlinkrl-output-") != std::string::npos)
      out.push_back(e.path().string());
  }
  return out;
}

}  // namespace

TEST_CASE("the drawing scripts' outputs follow the C++ writer's rules", "[reliability][helper-outputs]") {
  const std::string dir = nlinkrl::test::fresh_dir("rel", "outputs", true);
  fs::create_directories(dir + "/other");
  const std::string animate = "animate " + kOutPolicy + " --seconds 0.2 --fps 5 --out ";
  // A symlink is kept; the file it points to is replaced (and a dangling link's target made).
  { std::ofstream(dir + "/other/t.gif") << "old"; }
  fs::create_symlink("other/t.gif", dir + "/link.gif");
  fs::create_symlink("other/new.gif", dir + "/dangling.gif");
  for (const char* name : {"link.gif", "dangling.gif"}) {
    INFO(name);
    CHECK(run_cli(animate + dir + "/" + name).code == 0);
    CHECK(fs::is_symlink(dir + "/" + name));
    CHECK(read_text(dir + "/" + name).rfind("GIF8", 0) == 0);
  }
  // A device is written through: /dev/full fails in one line, /dev/null succeeds; neither replaced.
  fs::create_symlink("/dev/full", dir + "/full.gif");
  fs::create_symlink("/dev/null", dir + "/null.gif");
  check_one_line_error(animate + dir + "/full.gif", "'" + dir + "/full.gif': No space left on device");
  CHECK(run_cli(animate + dir + "/null.gif").code == 0);
  CHECK(fs::is_symlink(dir + "/full.gif"));
  CHECK(fs::is_symlink(dir + "/null.gif"));
  CHECK(fs::is_character_file("/dev/full"));
  CHECK(fs::is_character_file("/dev/null"));
  // A target that cannot be made (no file can be created in /proc/sys, even as root).
  fs::create_symlink("/proc/sys/nlinkrl-test.gif", dir + "/proc.gif");
  check_one_line_error(animate + dir + "/proc.gif", "proc.gif'");

  // zone.png: the same rules through plot_zone.py.
  const std::string zone = "zone " + kOutPolicy + " --grid 2 --tests-per-cell 1 --n-eval 50 --out ";
  fs::create_directories(dir + "/z");
  fs::create_symlink("/dev/full", dir + "/z/zone.png");
  check_one_line_error(zone + dir + "/z", "zone.png': No space left on device");
  CHECK(fs::is_symlink(dir + "/z/zone.png"));
  fs::remove(dir + "/z/zone.png");
  fs::create_symlink("../other/p.png", dir + "/z/zone.png");
  CHECK(run_cli(zone + dir + "/z").code == 0);
  CHECK(fs::is_symlink(dir + "/z/zone.png"));
  CHECK(read_text(dir + "/other/p.png").substr(1, 3) == "PNG");
  fs::remove(dir + "/z/zone.png");
  fs::create_symlink("/proc/sys/nlinkrl-test.png", dir + "/z/zone.png");
  check_one_line_error(zone + dir + "/z", "zone.png'");
  fs::create_directories(dir + "/y/zone.png");
  check_one_line_error(zone + dir + "/y", "zone.png': it is a directory");
  // A regular zone.png is replaced by a new file (renamed over, not rewritten in place).
  fs::create_directories(dir + "/r");
  { std::ofstream(dir + "/r/zone.png") << "old"; }
  fs::create_hard_link(dir + "/r/zone.png", dir + "/r/keep");
  CHECK(run_cli(zone + dir + "/r").code == 0);
  CHECK(read_text(dir + "/r/keep") == "old");  // the old inode untouched
  CHECK(read_text(dir + "/r/zone.png").substr(1, 3) == "PNG");
  CHECK(outputs_temporaries(dir).empty());
}
