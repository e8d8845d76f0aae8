#pragma once
// TOML text to a value, a syntax error as InputError naming the file and line (scenes and
// sweep files alike; implemented in scene.cpp).
#include <string>
#include <toml.hpp>

namespace jamdem {

toml::value parse_toml_text(const std::string& text, const std::string& name);

}  // namespace jamdem
