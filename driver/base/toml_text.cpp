#include "driver/base/toml_text.hpp"

#include <sstream>

#include "driver/base/errors.hpp"

namespace jamdem {

void check_toml_nesting(const std::string& text, const std::string& name, int max_depth) {
  // The parser descends once per array or inline table; a file of a few kilobytes of '['
  // would exhaust the stack before any error could be reported. So the brackets are counted
  // first, outside strings and comments, the way TOML reads them. Table headers ([run],
  // [[a]]) count too, but close on their own line.
  int depth = 0, line = 1;
  for (std::size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (c == '\n') {
      ++line;
    } else if (c == '#') {
      while (i + 1 < text.size() && text[i + 1] != '\n') ++i;
    } else if (c == '"' || c == '\'') {
      const bool multi = text.compare(i, 3, std::string(3, c)) == 0;
      const std::string close = multi ? std::string(3, c) : std::string(1, c);
      std::size_t k = i + close.size();
      while (k < text.size() && text.compare(k, close.size(), close) != 0) {
        if (text[k] == '\n') ++line;
        if (c == '"' && text[k] == '\\') ++k;  // an escaped character, a quote included
        if (!multi && text[k] == '\n') break;  // an unclosed one-line string: the parser says so
        ++k;
      }
      i = std::min(text.size(), k + close.size()) - 1;
    } else if (c == '[' || c == '{') {
      if (++depth > max_depth)
        throw InputError(name + ":" + std::to_string(line) + ": arrays or inline tables nested more than " +
                         std::to_string(max_depth) + " deep; refused before parsing (the format needs at most 2)");
    } else if ((c == ']' || c == '}') && depth > 0) {
      --depth;
    }
  }
}

toml::value parse_toml_text(const std::string& text, const std::string& name) {
  check_toml_nesting(text, name);
  try {
    std::istringstream is(text);
    return toml::parse(is, name);
  } catch (const toml::syntax_error& e) {
    throw InputError(name + ": TOML syntax error:\n" + e.what());
  } catch (const std::exception& e) {
    throw InputError(name + ": " + e.what());
  }
}

}  // namespace jamdem
