#pragma once
// The smoke world's map for the live driver's tests, taught once per build (built_once) and
// shared by every test process.

#include <filesystem>
#include <memory>

#include "built_once.hpp"
#include "evtr/app/sim_runs.hpp"
#include "evtr/hw/sim/world.hpp"

namespace evtr::test {

/// The smoke map, or null when it could not be taught.
inline std::unique_ptr<app::SimMap> live_smoke_map() {
  namespace fs = std::filesystem;
  const fs::path dir = built_once("live-smoke", "/proc/self/exe", [](const fs::path& d) {
    auto world = sim::load_world(fs::path(EVTR_SOURCE_DIR) / "assets/worlds/smoke.yaml");
    if (!world) return false;
    app::SimTeachOptions opt;
    opt.teach = app::Config{}.teach_config();
    opt.sync = false;
    return app::sim_teach(*world, app::Config{}, opt, d / "map").has_value();
  });
  if (dir.empty()) return nullptr;
  auto loaded = app::load_sim_map(dir / "map");
  return loaded ? std::make_unique<app::SimMap>(std::move(*loaded)) : nullptr;
}

}  // namespace evtr::test
