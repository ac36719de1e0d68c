// MuJoCo (Debian's libmujoco-dev, a different formulation: recursive composite-rigid-body
// algorithm on the MJCF model) as an independent reference for the equations of motion.
#ifdef NLINKRL_HAVE_MUJOCO
#include <cstdio>

#include <catch2/catch.hpp>
#include <mujoco/mujoco.h>
#include <unistd.h>

#include "nlinkrl/env/mujoco_xml.hpp"
#include "nlinkrl/env/pendulum_batch.hpp"
#include "nlinkrl/util/atomic_file.hpp"

using namespace nlinkrl;

TEST_CASE("trajectories match MuJoCo's on the same model", "[env][physics][mujoco]") {
  for (int links : {1, 2, 3}) {
    ModelOptions o;
    o.links = links;
    o.substeps = 20;
    PendulumModel model(o);
    const std::string path = "/tmp/nlinkrl-test-mujoco-" + std::to_string(::getpid()) + ".xml";
    write_file_atomic(path, mujoco_xml(model));
    char error[1000] = "";
    mjModel* m = mj_loadXML(path.c_str(), nullptr, error, sizeof(error));
    std::remove(path.c_str());
    REQUIRE(m != nullptr);
    mjData* d = mj_makeData(m);
    REQUIRE(m->nq == links + 1);

    PendulumBatch batch(model, 1);
    const std::vector<double> q0{0.05, 0.04, -0.03, 0.02};
    for (int i = 0; i <= links; ++i) {
      batch.states()(0, i) = q0[i];
      d->qpos[i] = i == 0 ? q0[i] : -q0[i];  // MuJoCo's hinge angle is -phi
    }
    double worst = 0;
    for (int step = 0; step < 50; ++step) {  // 1 s under a varying force
      const double f = 2.0 * std::sin(0.2 * step);
      batch.integrate(&f);
      d->ctrl[0] = f;
      for (int s = 0; s < o.substeps; ++s) mj_step(m, d);
      for (int i = 0; i <= links; ++i) {
        const double sign = i == 0 ? 1.0 : -1.0;
        worst = std::max(worst, std::abs(batch.states()(0, i) - sign * d->qpos[i]));
        worst = std::max(worst, std::abs(batch.states()(0, links + 1 + i) - sign * d->qvel[i]));
      }
    }
    INFO("links = " << links << ", max deviation from MuJoCo = " << worst);
    CHECK(worst < 1e-8);
    CHECK(std::abs(batch.states()(0, 1)) > 0.05);  // it moved
    mj_deleteData(d);
    mj_deleteModel(m);
  }
}
#endif
