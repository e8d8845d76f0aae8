#pragma once
// Helpers for tests that run the jamdem binary (JAMDEM_BIN) in a temporary directory.
#include <gtest/gtest.h>
#include <hdf5.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "driver/base/spawn.hpp"

namespace jamdem::test {

namespace fs = std::filesystem;

class TempDir {
 public:
  explicit TempDir(const std::string& tag) {
    static std::atomic<int> counter{0};
    path_ = fs::temp_directory_path() /
            ("jamdem_" + tag + "_" + std::to_string(::getpid()) + "_" + std::to_string(counter++));
    fs::remove_all(path_);
    fs::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  const fs::path& path() const { return path_; }
  std::string file(const std::string& name, const std::string& text) const {
    std::ofstream(path_ / name) << text;
    return (path_ / name).string();
  }

 private:
  fs::path path_;
};

struct Result {
  int rc;
  std::string out, err;
};

// A string attribute of the root group of an HDF5 file ("" when the file or the attribute is missing).
inline std::string root_attr(const fs::path& file, const char* name) {
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  const hid_t f = H5Fopen(file.string().c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (f < 0) return "";
  std::string out;
  const hid_t a = H5Aopen(f, name, H5P_DEFAULT);
  if (a >= 0) {
    const hid_t t = H5Tcopy(H5T_C_S1);
    H5Tset_size(t, H5T_VARIABLE);
    H5Tset_cset(t, H5T_CSET_UTF8);
    char* p = nullptr;
    if (H5Aread(a, t, &p) >= 0 && p) out = p;
    if (p) H5free_memory(p);
    H5Tclose(t);
    H5Aclose(a);
  }
  H5Fclose(f);
  return out;
}

inline std::string slurp(const fs::path& p) {
  std::ifstream in(p);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// The words of a command line written as a shell would split it: blanks separate words,
// '...' is literal, "..." keeps blanks and takes \" and \\, a backslash outside quotes
// takes the next character. No expansion of any kind: the words go to run_child, no shell.
inline std::vector<std::string> shell_words(const std::string& line) {
  std::vector<std::string> words;
  std::string w;
  bool in_word = false;
  for (std::size_t k = 0; k < line.size(); ++k) {
    const char c = line[k];
    if (c == ' ' || c == '\t') {
      if (in_word) words.push_back(w), w.clear(), in_word = false;
    } else if (c == '\'') {
      in_word = true;
      const auto end = line.find('\'', k + 1);
      EXPECT_NE(end, std::string::npos) << "unbalanced ' in: " << line;
      if (end == std::string::npos) return words;
      w += line.substr(k + 1, end - k - 1);
      k = end;
    } else if (c == '"') {
      in_word = true;
      for (++k; k < line.size() && line[k] != '"'; ++k) {
        if (line[k] == '\\' && k + 1 < line.size() && (line[k + 1] == '"' || line[k + 1] == '\\')) ++k;
        w += line[k];
      }
      EXPECT_LT(k, line.size()) << "unbalanced \" in: " << line;
    } else if (c == '\\' && k + 1 < line.size()) {
      in_word = true;
      w += line[++k];
    } else {
      in_word = true;
      w += c;
    }
  }
  if (in_word) words.push_back(w);
  return words;
}

// Runs the jamdem binary in d with the arguments (shell_words of args), stdout and stderr
// to d/stdout.txt and d/stderr.txt, started with an argument vector (no shell).
// Runs args in d, stdout and stderr to the files d/out and d/err, and reads them back.
inline Result run_in(const TempDir& d, const std::vector<std::string>& args, const char* out, const char* err) {
  const auto c = run_child(args, {d.path().string(), (d.path() / out).string(), (d.path() / err).string()});
  Result r;
  r.rc = c.started && c.signal == 0 ? c.exit_code : -1;
  r.out = slurp(d.path() / out);
  r.err = slurp(d.path() / err);
  return r;
}

inline Result run_bin_argv(const TempDir& d, std::vector<std::string> args) {
  args.insert(args.begin(), JAMDEM_BIN);
  return run_in(d, args, "stdout.txt", "stderr.txt");
}

inline Result run_bin(const TempDir& d, const std::string& args) { return run_bin_argv(d, shell_words(args)); }

// Runs tests/figure_checks.py with these words (its options, "--", a plot script and its
// arguments) in d: every figure the script saves checked for what a printed figure must
// not have (text under 8 pt, titles, overlapping labels, a legend over data). rc 0: none.
inline Result figure_checks(const TempDir& d, std::vector<std::string> args) {
  args.insert(args.begin(), {"/usr/bin/python3", std::string(JAMDEM_SOURCE_DIR) + "/tests/figure_checks.py"});
  return run_in(d, args, "checks.txt", "checks_err.txt");
}

// Whether /usr/bin/python3 imports these modules (e.g. "matplotlib, h5py"); no shell.
inline bool python_imports(const std::string& modules) {
  return run_child({"/usr/bin/python3", "-c", "import " + modules}, {"", "/dev/null", "/dev/null"}).ok();
}

}  // namespace jamdem::test
