// The page's npm files are in the build tree, copied from web/node_modules (no download).

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

namespace {
namespace fs = std::filesystem;

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

TEST(WebPage, UPlotIsCopiedIntoTheBuildTree) {
  const fs::path page = EVTR_WEB_PAGE_DIR;
  const fs::path npm = fs::path(EVTR_SOURCE_DIR) / "web" / "node_modules" / "uplot" / "dist";
  for (const char* name : {"uPlot.iife.min.js", "uPlot.min.css"}) {
    ASSERT_TRUE(fs::is_regular_file(page / "vendor" / name)) << (page / "vendor" / name);
    const std::string copy = slurp(page / "vendor" / name);
    EXPECT_GT(copy.size(), 1000u) << name;
    EXPECT_EQ(copy, slurp(npm / name)) << name << " differs from web/node_modules";
  }
  // The built script defines the global the page uses.
  EXPECT_NE(slurp(page / "vendor" / "uPlot.iife.min.js").find("uPlot"), std::string::npos);
}

}  // namespace
