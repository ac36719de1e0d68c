// Presets (presets/NAME.toml): named layers of settings under a config file and the flags.
// A preset may start from another (`base = "paper"`) and list only what differs, and may hold
// values per number of links in [links.N.<section>] tables, chosen by the training's N.
#pragma once

#include <string>
#include <vector>

#include <toml++/toml.h>

#include "nlinkrl/config/train_config.hpp"

namespace nlinkrl {

// One layer of settings ([section] key = value) and where it came from, for error messages.
struct ConfigLayer {
  toml::table table;
  std::string origin;
};

// The layers in order over the defaults for their number of links (a later value wins;
// model.links from the last layer that sets it, or links_override when > 0).
TrainConfig config_from_layers(const std::vector<ConfigLayer>& layers, int links_override = 0);

// A TOML file as a layer; UserError "path:line:column: ..." when it does not parse.
ConfigLayer config_file_layer(const std::string& path);

// presets/NAME.toml ($NLINKRL_PRESETS, else beside the binary, else the source tree); a
// one-line UserError naming the presets there for an unknown name.
std::string find_preset(const std::string& name);
// The preset's layers for a training of `links` links: its base's (recursively), its shared
// values, then its [links.<links>] values. UserError when it has values per N but none for
// `links`.
std::vector<ConfigLayer> preset_layers(const std::string& name, int links);

}  // namespace nlinkrl
