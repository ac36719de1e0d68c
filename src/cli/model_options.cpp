#include "commands.hpp"

namespace nlinkrl::cli {

void add_model_options(CLI::App& app, ModelOptions& o, bool with_links) {
  if (with_links) app.add_option("--links", o.links, "number of pendulum links N >= 1")->capture_default_str();
  app.add_option("--substeps", o.substeps, "RK4 steps per 0.02 s step")->capture_default_str();
  app.add_option("--length-scale", o.length_scale, "scale of every link length (modified environment)")
      ->capture_default_str();
  app.add_option("--mass-scale", o.mass_scale, "scale of every link mass (modified environment)")
      ->capture_default_str();
  app.add_option("--friction", o.friction, "Coulomb joint friction f_rel (torque f_rel*m*g*L)")
      ->capture_default_str();
}

ModelOptions model_options_with_flags(ModelOptions o, const ModelOptions& flags, const CLI::App& app) {
  if (app.count("--length-scale")) o.length_scale = flags.length_scale;
  if (app.count("--mass-scale")) o.mass_scale = flags.mass_scale;
  if (app.count("--friction")) o.friction = flags.friction;
  if (app.count("--substeps")) o.substeps = flags.substeps;
  return o;
}

}  // namespace nlinkrl::cli
