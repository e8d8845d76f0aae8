// Corruption fuzzer for the files jamdem reads back (docs/reliability.md): a checkpoint and a
// sweep result are written once, then each case damages a copy (one flipped bit, a run of
// zeroed or random bytes, a truncation; anywhere in the file) and reads it in a child
// process under a time limit. Every outcome must be a refusal (the reader's own error) or an
// exact read (what was written, bit for bit, when the damage changed nothing that is read);
// a crash, a hang, an exception of another kind or a read that differs is a failure. Then a
// run is resumed from a damaged checkpoint beside a good FILE.prev: it must fall back and
// end with the uninterrupted run's state hash.
//   corruption_fuzz --cases N --seed S [--dir D]
#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "driver/cli/run.hpp"
#include "driver/output/checkpoint.hpp"
#include "driver/sweep/sweep.hpp"

using namespace jamdem;
namespace fs = std::filesystem;

namespace {

const char* kScene = R"(
[particles]
count = 200
phi = 0.5
seed = 3
speed = 1.0
[contact]
mu = 0.4
[run]
steps = 1200
output_every = 100
)";

const char* kSweep = R"(
[sweep]
scene = "base.toml"
samples = 1
[set]
"run.steps" = 200
[grid]
"contact.mu" = [0.0, 0.4]
)";

std::vector<char> slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}

void spit(const fs::path& p, const std::vector<char>& b) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out.write(b.data(), static_cast<std::streamsize>(b.size()));
}

// One damage, chosen by the generator.
std::string damage(std::vector<char>& b, std::mt19937_64& rng) {
  const std::size_t n = b.size();
  const int kind = static_cast<int>(rng() % 4);
  const std::size_t at = rng() % n;
  if (kind == 0) {
    const int bit = static_cast<int>(rng() % 8);
    b[at] = static_cast<char>(b[at] ^ (1 << bit));
    return "bit " + std::to_string(bit) + " of byte " + std::to_string(at);
  }
  if (kind == 1 || kind == 2) {
    const std::size_t len = std::min<std::size_t>(n - at, 1 + rng() % 64);
    for (std::size_t k = 0; k < len; ++k) b[at + k] = kind == 1 ? 0 : static_cast<char>(rng());
    return std::string(kind == 1 ? "zeroed" : "random") + " bytes " + std::to_string(at) + ".." +
           std::to_string(at + len);
  }
  b.resize(at);
  return "truncated to " + std::to_string(at) + " bytes";
}

// Outcome of reading a damaged file in a child: 0 exact, 1 refused, 2 read but different,
// 3 another exception, 128 + signal a crash, -1 a hang.
enum Outcome { Exact = 0, Refused = 1, Different = 2, OtherError = 3 };

template <class Read>
int in_child(Read read, unsigned seconds) {
  const pid_t pid = fork();
  if (pid == 0) {
    alarm(seconds);
    _exit(read());
  }
  int status = 0;
  waitpid(pid, &status, 0);
  if (WIFEXITED(status)) return WEXITSTATUS(status);
  if (WIFSIGNALED(status)) return WTERMSIG(status) == SIGALRM ? -1 : 128 + WTERMSIG(status);
  return -2;
}

struct Tally {
  int exact = 0, refused = 0, bad = 0;
  void add(int outcome, const std::string& what, const std::string& file) {
    if (outcome == Exact)
      ++exact;
    else if (outcome == Refused)
      ++refused;
    else {
      ++bad;
      std::fprintf(stderr, "FAIL %s (%s): %s\n", file.c_str(), what.c_str(),
                   outcome == -1           ? "hang (no answer in the time limit)"
                   : outcome == Different  ? "read, but not what was written"
                   : outcome == OtherError ? "an error of another kind"
                   : outcome >= 128        ? ("crash, signal " + std::to_string(outcome - 128)).c_str()
                                           : "unknown");
    }
  }
};

int read_checkpoint_case(const std::string& path, std::uint64_t want) {
  try {
    const Bag b = read_checkpoint_file(path);
    return b.checksum() == want ? Exact : Different;
  } catch (const CheckpointError&) {
    return Refused;
  } catch (...) {
    return OtherError;
  }
}

int read_sweep_case(const std::string& path, const std::map<std::string, std::string>& want) {
  try {
    read_sweep_h5(path);
    return h5_dataset_contents(path) == want ? Exact : Different;
  } catch (const InputError&) {
    return Refused;
  } catch (...) {
    return OtherError;
  }
}

}  // namespace

int main(int argc, char** argv) {
  int cases = 200;
  std::uint64_t seed = 1;
  fs::path dir = fs::temp_directory_path() / ("jamdem_fuzz_" + std::to_string(getpid()));
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string k = argv[i];
    if (k == "--cases") cases = std::atoi(argv[i + 1]);
    if (k == "--seed") seed = std::strtoull(argv[i + 1], nullptr, 10);
    if (k == "--dir") dir = argv[i + 1];
  }
  fs::create_directories(dir);
  {
    std::ofstream(dir / "base.toml") << kScene;
    std::ofstream(dir / "s.toml") << kSweep;
  }
  // the reference run, and two checkpoints (600 and 1200 steps; .prev is the first)
  RunOptions o;
  o.scene_path = (dir / "base.toml").string();
  o.backend = "scalar";
  o.quiet = true;
  const RunOutcome full = run_scene(o);
  o.checkpoint.path = (dir / "c.h5").string();
  o.checkpoint.every_steps = 600;
  if (run_scene(o).status != 0 || !fs::exists(dir / "c.h5.prev")) {
    std::fprintf(stderr, "corruption_fuzz: could not make the checkpoints\n");
    return 1;
  }
  fs::copy_file(dir / "c.h5.prev", dir / "good.h5", fs::copy_options::overwrite_existing);
  SweepOptions so;
  so.out = (dir / "r.h5").string();
  so.quiet = true;
  so.workers = 1;
  so.checkpoint_every_seconds = 0;
  run_sweep(load_sweep_file((dir / "s.toml").string()), so);
  const std::uint64_t ck_sum = read_checkpoint_file((dir / "good.h5").string()).checksum();
  const auto sweep_contents = h5_dataset_contents(so.out);
  const std::vector<char> ck = slurp(dir / "good.h5"), sw = slurp(so.out);

  std::mt19937_64 rng(seed);
  Tally t;
  const std::string bad = (dir / "bad.h5").string();
  for (int c = 0; c < cases; ++c) {
    const bool sweep = c % 2 == 1;
    std::vector<char> b = sweep ? sw : ck;
    const std::string what = damage(b, rng);
    spit(bad, b);
    const int out = sweep ? in_child([&] { return read_sweep_case(bad, sweep_contents); }, 20)
                          : in_child([&] { return read_checkpoint_case(bad, ck_sum); }, 20);
    t.add(out, what, sweep ? "sweep result" : "checkpoint");
  }
  // resumes from a damaged checkpoint with a good one beside it
  int fallbacks = 0;
  for (int c = 0; c < 3; ++c) {
    std::vector<char> b = slurp(dir / "c.h5");
    const std::vector<char> prev = ck;
    const std::string what = damage(b, rng);
    spit(dir / "r.ck.h5", b);
    spit(dir / "r.ck.h5.prev", prev);
    RunOptions r;
    r.resume = (dir / "r.ck.h5").string();
    r.backend = "scalar";
    r.quiet = true;
    const int rc = in_child(
        [&] {
          const RunOutcome out = run_scene(r);
          return out.status == 0 && out.state_hash == full.state_hash ? 0 : 3;
        },
        120);
    if (rc == 0)
      ++fallbacks;
    else
      t.add(rc == 3 ? OtherError : rc, what + ", resumed", "checkpoint beside a good .prev");
  }
  std::printf(
      "corruption_fuzz: %d cases (seed %llu): %d refused, %d read exactly, %d failures; %d of 3 resumes "
      "beside a good .prev ended with the uninterrupted hash %s\n",
      cases, static_cast<unsigned long long>(seed), t.refused, t.exact, t.bad, fallbacks, full.state_hash.c_str());
  fs::remove_all(dir);
  return t.bad == 0 && fallbacks == 3 ? 0 : 1;
}
