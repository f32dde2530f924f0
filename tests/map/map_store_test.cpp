// The map directory: round trip, what the files look like, and validate_map() finding each kind
// of problem with its file and line.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "evtr/frames/png.hpp"
#include "evtr/map/map_store.hpp"
#include "map_test_util.hpp"
#include "run_cli.hpp"

namespace evtr::test {
namespace {

namespace fs = std::filesystem;

// Writes a map of `n` nodes; finished unless told otherwise.
void write_map(const fs::path& dir, std::uint32_t n, bool finish = true, MapParameters p = small_parameters()) {
  MapWriterOptions o;
  o.config_yaml = "log_level: info\n";
  auto w = MapWriter::create(dir, p, o);
  ASSERT_TRUE(w) << w.error().message;
  for (std::uint32_t i = 0; i < n; ++i) {
    const BinaryFrame f = random_frame(p.frame.width, p.frame.height, i);
    auto ok = w->append(test_node(i), f.view());
    ASSERT_TRUE(ok) << ok.error().message;
  }
  if (finish) {
    ASSERT_TRUE(w->finish());
  }
}

void write_text(const fs::path& p, const std::string& s) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out << s;
}

// Replaces the first occurrence of `from` in a file.
void edit(const fs::path& p, const std::string& from, const std::string& to) {
  std::string s = slurp(p);
  const auto at = s.find(from);
  ASSERT_NE(at, std::string::npos) << from;
  s.replace(at, from.size(), to);
  write_text(p, s);
}

// The one issue of a report with this severity, file name and line (fails when absent).
const MapIssue* find_issue(const MapReport& r, IssueSeverity sev, const fs::path& file, int line) {
  for (const auto& i : r.issues)
    if (i.severity == sev && i.file == file.string() && i.line == line) return &i;
  return nullptr;
}

std::string dump(const MapReport& r) {
  std::string s;
  for (const auto& i : r.issues) s += i.to_string() + "\n";
  return s;
}

TEST(MapStore, RoundTrip) {
  TempDir tmp;
  const fs::path dir = tmp / "map";
  MapParameters p = small_parameters();
  p.window = FrameWindow::time;
  p.values = FrameValues::signed_pm1;
  p.n_events = 5000;
  p.stride_events = 50;
  p.delta_d_m = 0.25;
  p.files.teach_events = "teach.raw";
  write_text(tmp / "teach.raw", "");
  {
    auto w = MapWriter::create(dir, p);
    ASSERT_TRUE(w) << w.error().message;
    for (std::uint32_t i = 0; i < 7; ++i) ASSERT_TRUE(w->append(test_node(i), random_frame(64, 36, i).view()));
    w->set_files({"../teach.raw", "", ""});
    ASSERT_TRUE(w->finish());
    EXPECT_FALSE(w->append(test_node(7), random_frame(64, 36, 7).view()));
  }
  auto m = load_map(dir);
  ASSERT_TRUE(m) << m.error().message;
  const MapParameters& q = m->parameters;
  EXPECT_EQ(q.format_version, 1);
  EXPECT_TRUE(q.complete);
  EXPECT_EQ(q.node_count, 7u);
  EXPECT_EQ(q.sensor, p.sensor);
  EXPECT_EQ(q.binning, 4);
  EXPECT_EQ(q.frame, p.frame);
  EXPECT_EQ(q.window, FrameWindow::time);
  EXPECT_EQ(q.values, FrameValues::signed_pm1);
  EXPECT_EQ(q.n_events, 5000);
  EXPECT_EQ(q.stride_events, 50);
  EXPECT_EQ(q.time_window_us, p.time_window_us);
  EXPECT_EQ(q.compress, 4);
  EXPECT_NEAR(q.fov_rad, p.fov_rad, 1e-12);
  EXPECT_DOUBLE_EQ(q.delta_d_m, 0.25);
  EXPECT_NEAR(q.delta_alpha_rad, p.delta_alpha_rad, 1e-12);
  EXPECT_EQ(q.files.teach_events, "../teach.raw");
  ASSERT_EQ(m->nodes.size(), 7u);
  ASSERT_EQ(m->frames.size(), 7u);
  for (std::uint32_t i = 0; i < 7; ++i) {
    expect_same_node(m->nodes[i], test_node(i));
    EXPECT_EQ(m->frames[i].data, random_frame(64, 36, i).data) << i;
  }
  EXPECT_EQ(m->turning_nodes(), 2u);
  double len = 0;
  for (std::uint32_t i = 1; i < 7; ++i) len += (test_node(i).T_odom_base.t() - test_node(i - 1).T_odom_base.t()).norm();
  EXPECT_NEAR(m->length_m(), len, 1e-12);

  const MapReport r = validate_map(dir);
  EXPECT_EQ(r.issues.size(), 0u) << dump(r);
  EXPECT_TRUE(r.complete);
  EXPECT_EQ(r.nodes, 7u);

  // Browsable: the header, one line per node, frames named by id, the config beside it.
  const std::string csv = slurp(dir / "nodes.csv");
  EXPECT_EQ(csv.substr(0, csv.find('\n')), "id,t_us,x_m,y_m,yaw_rad,kind");
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 8);
  EXPECT_TRUE(fs::exists(dir / "frames/000006.png"));
  EXPECT_FALSE(fs::exists(dir / "config.yaml"));  // no config given here
  auto nodes_only = read_map_nodes(dir);
  ASSERT_TRUE(nodes_only);
  EXPECT_EQ(nodes_only->nodes.size(), 7u);
  EXPECT_TRUE(nodes_only->frames.empty());
}

MapWriterOptions overwrite() {
  MapWriterOptions o;
  o.overwrite = true;
  return o;
}

TEST(MapStore, WriterRefusesToClobberAndChecksNodes) {
  TempDir tmp;
  write_text(tmp / "precious.txt", "x");
  auto w = MapWriter::create(tmp.path(), small_parameters(), overwrite());
  ASSERT_FALSE(w);  // not a map: never deleted
  EXPECT_TRUE(fs::exists(tmp / "precious.txt"));

  write_map(tmp / "m", 2);
  EXPECT_FALSE(MapWriter::create(tmp / "m", small_parameters()));
  auto again = MapWriter::create(tmp / "m", small_parameters(), overwrite());
  ASSERT_TRUE(again) << again.error().message;
  EXPECT_FALSE(fs::exists(tmp / "m/frames/000000.png"));
  EXPECT_FALSE(again->append(test_node(1), random_frame(64, 36, 1).view()));  // id must be 0
  EXPECT_FALSE(again->append(test_node(0), random_frame(32, 36, 1).view()));  // frame size
  EXPECT_TRUE(again->append(test_node(0), random_frame(64, 36, 1).view()));

  MapParameters bad = small_parameters();
  bad.frame.width = 65;
  auto e = MapWriter::create(tmp / "bad", bad);
  ASSERT_FALSE(e);
  EXPECT_NE(e.error().message.find("frames.width"), std::string::npos) << e.error().message;
}

TEST(MapStore, UnfinishedMapLoadsWithAWarning) {
  TempDir tmp;
  write_map(tmp / "m", 3, false);
  const std::string yaml = slurp(tmp / "m/map.yaml");
  EXPECT_NE(yaml.find("complete: false"), std::string::npos);
  auto m = load_map(tmp / "m");
  ASSERT_TRUE(m) << m.error().message;
  EXPECT_EQ(m->nodes.size(), 3u);
  EXPECT_FALSE(m->parameters.complete);
  const MapReport r = validate_map(tmp / "m");
  EXPECT_EQ(r.errors(), 0u) << dump(r);
  ASSERT_EQ(r.warnings(), 1u) << dump(r);
  EXPECT_NE(r.issues[0].message.find("incomplete teach"), std::string::npos);
  EXPECT_EQ(r.issues[0].file, (tmp / "m/map.yaml").string());
  EXPECT_EQ(r.issues[0].line, 3);
  EXPECT_FALSE(r.complete);
}

TEST(MapStore, TornLastLineIsAWarning) {
  TempDir tmp;
  const fs::path d = tmp / "m";
  write_map(d, 4, false);
  std::string csv = slurp(d / "nodes.csv");
  csv.resize(csv.size() - 10);  // cut into the line of node 3
  write_text(d / "nodes.csv", csv);
  const MapReport r = validate_map(d);
  EXPECT_EQ(r.errors(), 0u) << dump(r);
  const MapIssue* torn = find_issue(r, IssueSeverity::warning, d / "nodes.csv", 5);
  ASSERT_NE(torn, nullptr) << dump(r);
  EXPECT_NE(torn->message.find("torn"), std::string::npos);
  // Node 3's frame exists without its line: the leftover of the interrupted write.
  EXPECT_NE(find_issue(r, IssueSeverity::warning, d / "frames/000003.png", 0), nullptr) << dump(r);
  auto m = load_map(d);
  ASSERT_TRUE(m) << m.error().message;
  EXPECT_EQ(m->nodes.size(), 3u);

  // In a map that says it is complete, the same thing is corruption.
  write_map(tmp / "c", 4, true);
  csv = slurp(tmp / "c/nodes.csv");
  csv.pop_back();
  write_text(tmp / "c/nodes.csv", csv);
  const MapReport rc = validate_map(tmp / "c");
  EXPECT_NE(find_issue(rc, IssueSeverity::error, tmp / "c/nodes.csv", 5), nullptr) << dump(rc);
  EXPECT_FALSE(load_map(tmp / "c"));
}

TEST(MapStore, ValidateFindsEveryProblemWithFileAndLine) {
  TempDir tmp;
  const fs::path d = tmp / "m";
  write_map(d, 8);
  // nodes.csv: line 3 (node 1) malformed, line 5 (node 3) bad kind, line 7 (node 5) repeats id 4,
  // line 8 (node 6) skips to 9, line 9 (node 7) goes back in time.
  std::string csv = slurp(d / "nodes.csv");
  std::vector<std::string> lines;
  for (std::size_t pos = 0; pos < csv.size();) {
    const auto nl = csv.find('\n', pos);
    lines.push_back(csv.substr(pos, nl - pos));
    pos = nl + 1;
  }
  ASSERT_EQ(lines.size(), 9u);
  lines[2] = "1,51000,0.2";
  lines[4] = lines[4].substr(0, lines[4].rfind(',')) + ",sideways";
  lines[6] = "4" + lines[6].substr(1);
  lines[7] = "9" + lines[7].substr(1);
  lines[8] = "10,5," + lines[8].substr(lines[8].find(',', lines[8].find(',') + 1) + 1);
  std::string out;
  for (const auto& l : lines) out += l + "\n";
  write_text(d / "nodes.csv", out);
  // frames: node 2's frame missing, node 4's the wrong size, an orphan frame.
  fs::remove(d / "frames/000002.png");
  ASSERT_TRUE(write_frame_png(random_frame(32, 36, 4).view(), d / "frames/000004.png"));
  ASSERT_TRUE(write_frame_png(random_frame(64, 36, 4).view(), d / "frames/000042.png"));
  // map.yaml: an out-of-range stride (line 12).
  edit(d / "map.yaml", "stride_events: 1000", "stride_events: 0");

  const MapReport r = validate_map(d);
  const fs::path csvp = d / "nodes.csv", yaml = d / "map.yaml";
  EXPECT_NE(find_issue(r, IssueSeverity::error, csvp, 3), nullptr) << dump(r);
  EXPECT_NE(find_issue(r, IssueSeverity::error, csvp, 5), nullptr) << dump(r);
  const MapIssue* repeat = find_issue(r, IssueSeverity::error, csvp, 7);
  ASSERT_NE(repeat, nullptr) << dump(r);
  EXPECT_NE(repeat->message.find("does not increase"), std::string::npos);
  const MapIssue* skip = find_issue(r, IssueSeverity::error, csvp, 8);
  ASSERT_NE(skip, nullptr) << dump(r);
  EXPECT_NE(skip->message.find("skips"), std::string::npos);
  const MapIssue* back = find_issue(r, IssueSeverity::error, csvp, 9);
  ASSERT_NE(back, nullptr) << dump(r);
  EXPECT_NE(back->message.find("goes back"), std::string::npos);
  EXPECT_NE(find_issue(r, IssueSeverity::error, d / "frames/000002.png", 0), nullptr) << dump(r);
  const MapIssue* size = find_issue(r, IssueSeverity::error, d / "frames/000004.png", 0);
  ASSERT_NE(size, nullptr) << dump(r);
  EXPECT_NE(size->message.find("32x36"), std::string::npos);
  EXPECT_NE(find_issue(r, IssueSeverity::error, d / "frames/000042.png", 0), nullptr) << dump(r);
  const MapIssue* stride = find_issue(r, IssueSeverity::error, yaml, 12);
  ASSERT_NE(stride, nullptr) << dump(r);
  EXPECT_NE(stride->message.find("frames.stride_events"), std::string::npos);
  // node_count 8 disagrees with the 6 readable lines (line 4 of map.yaml).
  EXPECT_NE(find_issue(r, IssueSeverity::error, yaml, 4), nullptr) << dump(r);
  EXPECT_EQ(r.nodes, 0u);

  auto m = load_map(d);
  ASSERT_FALSE(m);
  EXPECT_NE(m.error().message.find("more errors"), std::string::npos) << m.error().message;
}

TEST(MapStore, ValidateReportsVersionSyntaxAndGeometry) {
  TempDir tmp;
  write_map(tmp / "v", 2);
  edit(tmp / "v/map.yaml", "format_version: 1", "format_version: 7");
  MapReport r = validate_map(tmp / "v");
  const MapIssue* v = find_issue(r, IssueSeverity::error, tmp / "v/map.yaml", 2);
  ASSERT_NE(v, nullptr) << dump(r);
  EXPECT_NE(v->message.find("unknown format version 7"), std::string::npos);

  write_map(tmp / "g", 2);
  edit(tmp / "g/map.yaml", "width: 64", "width: 60");  // frames.width on line 8
  r = validate_map(tmp / "g");
  EXPECT_NE(find_issue(r, IssueSeverity::error, tmp / "g/map.yaml", 8), nullptr) << dump(r);

  write_map(tmp / "s", 2);
  edit(tmp / "s/map.yaml", "binning: 4", "binning: [4");
  r = validate_map(tmp / "s");
  ASSERT_EQ(r.errors(), 1u) << dump(r);
  EXPECT_NE(r.issues[0].message.find("not valid YAML"), std::string::npos);

  write_map(tmp / "k", 2);
  edit(tmp / "k/map.yaml", "  compress: 4\n", "  compres: 4\n");
  r = validate_map(tmp / "k");
  EXPECT_NE(find_issue(r, IssueSeverity::warning, tmp / "k/map.yaml", 17), nullptr) << dump(r);  // unknown key
  EXPECT_GE(r.errors(), 1u) << dump(r);  // missing match.compress

  write_map(tmp / "h", 1);
  edit(tmp / "h/nodes.csv", "id,t_us", "ID,t_us");
  r = validate_map(tmp / "h");
  EXPECT_NE(find_issue(r, IssueSeverity::error, tmp / "h/nodes.csv", 1), nullptr) << dump(r);

  r = validate_map(tmp / "nothing");
  EXPECT_EQ(r.errors(), 1u);
  fs::create_directories(tmp / "empty");
  r = validate_map(tmp / "empty");
  EXPECT_NE(find_issue(r, IssueSeverity::error, tmp / "empty/map.yaml", 0), nullptr) << dump(r);
}

}  // namespace
}  // namespace evtr::test
