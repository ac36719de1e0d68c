#include <fmt/format.h>

#include "commands.hpp"
#include "nlinkrl/util/error.hpp"

namespace nlinkrl::cli {

void add_model_options(CLI::App& app, ModelOptions& o, bool with_links) {
  if (with_links) app.add_option("--links", o.links, "number of pendulum links N >= 1")->capture_default_str();
  app.add_option("--substeps", o.substeps,
                 "integrator steps per 0.02 s step (0: RK4 1/3/6 for 1/2/3 links, generalized-alpha 1)")
      ->capture_default_str();
  app.add_option("--length-scale", o.length_scale, "scale of every link length (modified environment)")
      ->capture_default_str();
  app.add_option("--mass-scale", o.mass_scale, "scale of every link mass (modified environment)")
      ->capture_default_str();
  app.add_option("--friction", o.friction, "Coulomb joint friction f_rel (torque f_rel*m*g*L)")
      ->capture_default_str();
  app.add_option("--friction-law", o.friction_law,
                 "friction's sign(w) near 0: tanh (tanh(w/eps)) | linear (w/eps within +-eps, Exudyn's)")
      ->capture_default_str()
      ->check(CLI::IsMember({"tanh", "linear"}));
  app.add_option("--friction-eps", o.friction_eps, "friction regularisation velocity eps [rad/s], > 0")
      ->capture_default_str();
  app.add_option("--integrator", o.integrator,
                 "rk4 | generalized-alpha (implicit, restarted every 0.02 s step as in Exudyn)")
      ->capture_default_str()
      ->check(CLI::IsMember({"rk4", "generalized-alpha"}));
  app.add_option("--rho-inf", o.rho_inf, "generalized-alpha spectral radius at infinite frequency, in [0, 1]")
      ->capture_default_str();
  app.add_option("--link-inertia", o.link_inertia,
                 "each link's inertia about its joint as a factor of m L^2, in [0.25, 1] (0.5: the paper's; "
                 "1/3: a thin rod's)")
      ->capture_default_str();
}

ModelOptions model_options_with_flags(ModelOptions o, const ModelOptions& flags, const CLI::App& app) {
  if (app.count("--length-scale")) o.length_scale = flags.length_scale;
  if (app.count("--mass-scale")) o.mass_scale = flags.mass_scale;
  if (app.count("--friction")) o.friction = flags.friction;
  if (app.count("--friction-law")) o.friction_law = flags.friction_law;
  if (app.count("--friction-eps")) o.friction_eps = flags.friction_eps;
  // Substeps recorded for another integrator are that integrator's: take the new one's default.
  if (app.count("--integrator") && flags.integrator != o.integrator) o.substeps = 0;
  if (app.count("--integrator")) o.integrator = flags.integrator;
  if (app.count("--rho-inf")) o.rho_inf = flags.rho_inf;
  if (app.count("--substeps")) o.substeps = flags.substeps;
  if (app.count("--link-inertia")) o.link_inertia = flags.link_inertia;
  reject_ignored_model_flags(o, app);
  return o;
}

void reject_ignored_model_flags(const ModelOptions& o, const CLI::App& app) {
  for (const char* name : {"--friction-law", "--friction-eps"})
    if (app.count(name) && !(o.friction > 0))
      throw UserError(fmt::format("{} applies only with joint friction (--friction > 0)", name));
  if (app.count("--rho-inf") && o.integrator != "generalized-alpha")
    throw UserError("--rho-inf applies only with --integrator generalized-alpha");
}

}  // namespace nlinkrl::cli
