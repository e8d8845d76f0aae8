#include "driver/output/checkpoint.hpp"

#include "driver/base/sealed_file.hpp"

#include <fcntl.h>
#include <hdf5.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <bit>
#include <cerrno>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <sstream>

#include "driver/base/atomic_file.hpp"
#include "driver/base/h5.hpp"
#include "driver/output/hdf5_out.hpp"
#include "driver/scene/scene.hpp"

namespace jamdem {

// ---- Bag and Archive ----

std::uint64_t Bag::checksum() const {
  // per entry, in path order: its path, type, size and bytes
  Hash64 hs;
  for (const auto& [path, e] : entries) {
    hs.bytes(reinterpret_cast<const unsigned char*>(path.data()), path.size());
    hs.word(static_cast<std::uint64_t>(e.type));
    hs.word(e.bytes.size());
    hs.bytes(e.bytes.data(), e.bytes.size());
  }
  return hs.h;
}

void Archive::bad(const std::string& name, const std::string& why) const {
  throw CheckpointError("checkpoint entry '" + path(name) + "': " + why);
}

Bag::Entry& Archive::entry(const std::string& name, Bag::Type t) {
  const std::string p = path(name);
  if (loading_) {
    auto it = bag_.entries.find(p);
    if (it == bag_.entries.end()) bad(name, "missing (the file is not a complete checkpoint of this engine)");
    if (it->second.type != t) bad(name, "has another type than expected");
    return it->second;
  }
  Bag::Entry& e = bag_.entries[p];
  e.type = t;
  return e;
}

void Archive::scalar(const std::string& name, Bag::Type t, void* v, std::size_t size) {
  Bag::Entry& e = entry(name, t);
  if (loading_) {
    if (e.read + size > e.bytes.size()) bad(name, "has fewer values than the records need");
    std::memcpy(v, e.bytes.data() + e.read, size);
    e.read += size;
  } else {
    const auto* p = static_cast<const unsigned char*>(v);
    e.bytes.insert(e.bytes.end(), p, p + size);
  }
}

void Archive::text(const std::string& name, std::string& v) {
  Bag::Entry& e = entry(name, Bag::Type::Text);
  if (loading_)
    v.assign(e.bytes.begin(), e.bytes.end());
  else
    e.bytes.assign(v.begin(), v.end());
}

// ---- scenes ----

void check_resume_scene(const Scene& saved, const Scene& given, std::uint64_t done_steps) {
  // The safe keys are taken from the saved scene; everything else must match line by line.
  Scene g = given;
  if (g.protocol.kind == Scene::Kind::Run && g.steps < done_steps)
    throw CheckpointError("run.steps = " + std::to_string(g.steps) + " is below the " + std::to_string(done_steps) +
                          " steps the checkpoint has already run");
  g.steps = saved.steps;
  if (g.output_every == 0) g.output_every = saved.sample_interval();  // the default follows steps
  auto lines = [](const std::string& t) {
    std::vector<std::string> out;
    std::istringstream is(t);
    std::string l;
    while (std::getline(is, l))
      if (!l.empty() && l[0] != '#') out.push_back(l);  // comments: the origin, derived values
    return out;
  };
  const auto a = lines(saved.resolved_toml()), b = lines(g.resolved_toml());
  std::string section;
  for (std::size_t k = 0; k < std::max(a.size(), b.size()); ++k) {
    const std::string la = k < a.size() ? a[k] : "(nothing)", lb = k < b.size() ? b[k] : "(nothing)";
    if (!la.empty() && la[0] == '[') section = la;
    if (la != lb)
      throw CheckpointError("the scene differs from the checkpoint's in " + section + ": checkpoint has `" + la +
                            "`, this scene `" + lb +
                            "`; only run.steps (more steps) may change on resume (docs/checkpoint.md)");
  }
}

// ---- pacing ----

namespace {
CheckpointListener& listener() {
  static CheckpointListener l;
  return l;
}
}  // namespace

Checkpointer::Checkpointer(CheckpointOptions opt, std::string scene_toml, std::string backend)
    : opt_(std::move(opt)),
      scene_(std::move(scene_toml)),
      backend_(std::move(backend)),
      last_time_(std::chrono::steady_clock::now()) {}

bool Checkpointer::due(std::uint64_t counter) {
  if (!enabled() || (have_last_ && counter == last_)) return false;
  if (opt_.every_steps > 0 && counter % opt_.every_steps == 0) return true;
  if (opt_.every_seconds > 0 &&
      std::chrono::duration<double>(std::chrono::steady_clock::now() - last_time_).count() >= opt_.every_seconds)
    return true;
  return false;
}

void Checkpointer::save(std::uint64_t counter, const std::function<void(Archive&)>& body) {
  Bag bag;
  Archive a(bag, false);
  std::string engine = "jamdem " JAMDEM_VERSION;
  std::string kind = "run";
  a.push("meta");
  a.text("scene", scene_);
  a.text("engine", engine);
  a.text("backend", backend_);
  a.text("out", out_);
  a.text("png", png_);
  a.u64("counter", counter);
  a.u64("every_steps", opt_.every_steps);
  a.f64("every_seconds", opt_.every_seconds);
  a.pop();
  body(a);
  if (extra_) extra_(a);
  if (bag.entries.count("protocol/stage")) kind = "protocol";
  a.push("meta");
  a.text("kind", kind);
  a.pop();
  write_checkpoint_file(opt_.path, bag, counter);
  last_ = counter;
  have_last_ = true;
  last_time_ = std::chrono::steady_clock::now();
  ++written_;
  if (listener()) listener()(opt_.path, counter);
}

void set_checkpoint_listener(CheckpointListener l) { listener() = std::move(l); }

}  // namespace jamdem
