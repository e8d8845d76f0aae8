#pragma once
// TOML text to a value, a syntax error as InputError naming the file and line (scenes,
// sweep files and --set values alike).
#include <string>
#include <toml.hpp>

namespace jamdem {

// Throws InputError naming the file and line when arrays or inline tables nest deeper than
// max_depth, before the (recursive) parser sees the text.
void check_toml_nesting(const std::string& text, const std::string& name, int max_depth = 32);

// Checks the nesting, then parses.
toml::value parse_toml_text(const std::string& text, const std::string& name);

}  // namespace jamdem
