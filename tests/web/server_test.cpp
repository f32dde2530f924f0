// The operator server against a running runtime (the simulator's smoke world in real time) on a
// loopback port: every status code of docs/http-api.md, the stream, control arbitration, paths
// under the maps folder, and a teach started and aborted through the API. The server's control
// arbitration runs on a ManualClock, so no test waits out its 2 s of silence.

#include <atomic>
#include <filesystem>
#include <fstream>
#include <functional>
#include <memory>
#include <string>
#include <chrono>
#include <algorithm>
#include <iterator>
#include <sstream>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "evtr/app/runtime.hpp"
#include "evtr/frames/png.hpp"
#include "evtr/hw/sim/world.hpp"
#include "evtr/map/map_store.hpp"
#include "evtr/web/server.hpp"
#include "temp_dir.hpp"

// Last: <httplib.h> brings <resolv.h>, whose `_res` macro breaks Eigen headers included after it.
#include <httplib.h>

namespace evtr::web {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

constexpr const char* kToken = "test-token-0123456789abcdef";
constexpr TimeUs kSilenceUs = 1'000'000;  // a holder silent this long may be replaced (2 s as shipped)

struct Served {
  test::TempDir dir;
  SteadyClock runtime_clock;
  std::unique_ptr<app::Runtime> runtime;
  std::unique_ptr<Server> server;
};

std::unique_ptr<Served> serve(std::size_t max_streams = 50) {
  auto s = std::make_unique<Served>();
  auto world = sim::load_world(fs::path(EVTR_SOURCE_DIR) / "assets/worlds/smoke.yaml");
  EXPECT_TRUE(world) << (world ? "" : world.error().message);
  if (!world) return nullptr;
  app::RuntimeOptions o;
  o.devices = app::parse_devices("sim:smoke", "").value();
  o.world = std::move(*world);
  o.maps = s->dir / "maps";
  o.runs = s->dir / "runs";
  o.teach.sync = false;
  o.control.silence_us = kSilenceUs;
  auto rt = app::Runtime::make(app::Config{}, std::move(o), s->runtime_clock);
  EXPECT_TRUE(rt) << (rt ? "" : rt.error().message);
  if (!rt) return nullptr;
  s->runtime = std::move(*rt);
  ServerOptions so;
  so.port = 0;
  so.token = Token{kToken, TokenSource::argument};
  so.page_dir = EVTR_WEB_PAGE_DIR;
  so.max_streams = max_streams;
  auto server = Server::make(*s->runtime, so);
  EXPECT_TRUE(server) << (server ? "" : server.error().message);
  if (!server) return nullptr;
  s->server = std::move(*server);
  return s;
}

httplib::Headers auth(const std::string& client = "") {
  httplib::Headers h{{"Authorization", std::string("Bearer ") + kToken}};
  if (!client.empty()) h.emplace("X-Evtr-Client", client);
  return h;
}

// POST /api/commands/<name> with the token and a client id.
httplib::Result post(httplib::Client& c, const std::string& name, const std::string& body, const std::string& client = "") {
  return c.Post(("/api/commands/" + name).c_str(), auth(client), body, "application/json");
}

json body_of(const httplib::Result& r) {
  EXPECT_TRUE(r) << "no response";
  if (!r) return json();
  auto j = json::parse(r->body, nullptr, false);
  EXPECT_FALSE(j.is_discarded()) << "not JSON: " << r->body.substr(0, 200);
  return j;
}

// Reads /api/stream until `done` holds for a status event or `max_events` have come; returns
// the last status seen (null when none).
json read_stream(httplib::Client& c, const httplib::Headers& headers, int max_events, const std::function<bool(const json&)>& done,
                 std::vector<std::string>* kinds = nullptr) {
  json last;
  std::string buffer;
  int events = 0;
  c.set_read_timeout(5, 0);
  c.Get("/api/stream", headers, [&](const char* data, std::size_t n) {
    buffer.append(data, n);
    for (auto end = buffer.find("\n\n"); end != std::string::npos; end = buffer.find("\n\n")) {
      const std::string event = buffer.substr(0, end);
      buffer.erase(0, end + 2);
      if (event.rfind(':', 0) == 0) continue;  // keep-alive comment
      const auto nl = event.find('\n');
      const std::string kind = event.substr(7, nl - 7);  // "event: <kind>"
      if (kinds) kinds->push_back(kind);
      if (kind != "status") continue;
      last = json::parse(event.substr(nl + 7));  // "data: "
      if (done(last) || ++events >= max_events) return false;
    }
    return true;
  });
  return last;
}

class ServerApi : public ::testing::Test {
 protected:
  void SetUp() override {
    s_ = serve();
    ASSERT_TRUE(s_ && s_->server);
    c_ = std::make_unique<httplib::Client>("127.0.0.1", s_->server->port());
    c_->set_read_timeout(10, 0);
  }
  std::unique_ptr<Served> s_;
  std::unique_ptr<httplib::Client> c_;
};

TEST_F(ServerApi, StatusIsTheSnapshotWithThisClientsControl) {
  auto r = c_->Get("/api/status");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  EXPECT_EQ(r->get_header_value("Content-Type"), "application/json");
  const json j = body_of(r);
  EXPECT_EQ(j["state"], "idle");
  EXPECT_TRUE(j["seq"].is_number_integer());
  EXPECT_TRUE(j.contains("queues") && j.contains("log") && j.contains("match"));
  EXPECT_EQ(j["control"], json({{"holder", nullptr}, {"silent", false}, {"you", false}}));
  EXPECT_TRUE(j["notice"].is_null());
  EXPECT_EQ(s_->server->url(), "http://127.0.0.1:" + std::to_string(s_->server->port()) + "/");
}

TEST_F(ServerApi, TheStreamSendsNewerSnapshots) {
  std::vector<std::string> kinds;
  std::vector<std::uint64_t> seqs;
  read_stream(*c_, {}, 4, [&](const json& j) {
    seqs.push_back(j["seq"].get<std::uint64_t>());
    return false;
  }, &kinds);
  ASSERT_EQ(seqs.size(), 4u);
  for (std::size_t i = 1; i < seqs.size(); ++i) EXPECT_GT(seqs[i], seqs[i - 1]) << "a stream sent a snapshot twice";
  ASSERT_FALSE(kinds.empty());
  EXPECT_EQ(kinds[0], "status");
  EXPECT_NE(std::find(kinds.begin(), kinds.end(), "control"), kinds.end()) << "the first event carries the control state";
}

TEST_F(ServerApi, PostsNeedTheTokenAndTheirOwnOrigin) {
  auto none = c_->Post("/api/commands/estop", "", "application/json");
  ASSERT_TRUE(none);
  EXPECT_EQ(none->status, 401);
  EXPECT_EQ(none->get_header_value("WWW-Authenticate"), "Bearer");
  EXPECT_EQ(body_of(none)["field"], "Authorization");
  auto wrong = c_->Post("/api/commands/estop", {{"Authorization", "Bearer not-the-token-0123456789"}}, "", "application/json");
  ASSERT_TRUE(wrong);
  EXPECT_EQ(wrong->status, 403);
  EXPECT_EQ(body_of(wrong)["error"], "wrong token");
  httplib::Headers evil = auth();
  evil.emplace("Origin", "http://evil.example");
  auto cross = c_->Post("/api/commands/estop", evil, "", "application/json");
  ASSERT_TRUE(cross);
  EXPECT_EQ(cross->status, 403);
  EXPECT_EQ(body_of(cross)["field"], "Origin");
  EXPECT_EQ(s_->runtime->snapshot()->state, MissionState::idle) << "a refused e-stop was carried out";
  // The page's own origin passes, and so does a script with no Origin.
  httplib::Headers own = auth();
  own.emplace("Origin", "http://127.0.0.1:" + std::to_string(s_->server->port()));
  auto ok = c_->Post("/api/commands/estop", own, "", "application/json");
  ASSERT_TRUE(ok);
  EXPECT_EQ(ok->status, 202) << ok->body;
  EXPECT_EQ(body_of(ok)["accepted"], "estop");
  // GETs on a loopback bind need no token.
  EXPECT_EQ(c_->Get("/api/status")->status, 200);
}

TEST_F(ServerApi, ALoopbackServerAnswersOnlyToLoopbackHosts) {
  auto rebound = c_->Get("/api/status", {{"Host", "evil.example:" + std::to_string(s_->server->port())}});
  ASSERT_TRUE(rebound);
  EXPECT_EQ(rebound->status, 403);
  EXPECT_EQ(body_of(rebound)["field"], "Host");
  auto local = c_->Get("/api/status", {{"Host", "localhost:" + std::to_string(s_->server->port())}});
  ASSERT_TRUE(local);
  EXPECT_EQ(local->status, 200);
}

TEST_F(ServerApi, BadRequestsAre400And404And413) {
  auto malformed = post(*c_, "teleop", "{\"v_mps\": ", "a");
  ASSERT_TRUE(malformed);
  EXPECT_EQ(malformed->status, 400);
  EXPECT_EQ(body_of(malformed)["field"], "body");
  auto range = post(*c_, "teleop", R"({"v_mps": 9, "w_radps": 0})", "a");
  EXPECT_EQ(range->status, 400);
  EXPECT_EQ(body_of(range)["field"], "v_mps");
  auto unknown_field = post(*c_, "repeat_start", R"({"map": "m", "lapz": 2})", "a");
  EXPECT_EQ(unknown_field->status, 400);
  EXPECT_EQ(body_of(unknown_field)["field"], "lapz");
  auto unknown = post(*c_, "fly", "{}");
  EXPECT_EQ(unknown->status, 404);
  EXPECT_NE(body_of(unknown)["error"].get<std::string>().find("unknown command 'fly'"), std::string::npos);
  auto path = c_->Get("/api/nothing-here");
  ASSERT_TRUE(path);
  EXPECT_EQ(path->status, 404);
  EXPECT_EQ(body_of(path)["status"], 404);
  auto big = post(*c_, "teleop", std::string(kMaxCommandBodyBytes + 1, ' '), "a");
  ASSERT_TRUE(big);
  EXPECT_EQ(big->status, 413);
  auto bad_client = c_->Get("/api/status", {{"X-Evtr-Client", "a b"}});
  EXPECT_EQ(bad_client->status, 400);
  EXPECT_EQ(body_of(bad_client)["field"], "X-Evtr-Client");
}

TEST_F(ServerApi, ControlDecidesWhoMovesTheRobot) {
  // Nobody holds control: a moving command is refused, a stopping one is not.
  auto nobody = post(*c_, "reset", "", "tab-a");
  EXPECT_EQ(nobody->status, 409);
  EXPECT_NE(body_of(nobody)["error"].get<std::string>().find("take_control first"), std::string::npos);
  auto take_anon = post(*c_, "take_control", "");
  EXPECT_EQ(take_anon->status, 400);
  EXPECT_EQ(body_of(take_anon)["field"], "X-Evtr-Client");

  auto a = post(*c_, "take_control", "", "tab-a");
  ASSERT_EQ(a->status, 200) << a->body;
  EXPECT_EQ(body_of(a)["control"]["you"], true);
  auto b = post(*c_, "take_control", "", "tab-b");
  EXPECT_EQ(b->status, 409);
  EXPECT_NE(body_of(b)["error"].get<std::string>().find("held by 'tab-a'"), std::string::npos);
  auto b_moves = post(*c_, "teach_start", R"({"map": "m"})", "tab-b");
  EXPECT_EQ(b_moves->status, 409);
  EXPECT_EQ(s_->runtime->snapshot()->state, MissionState::idle);
  // An e-stop from anyone with the token.
  auto b_stops = post(*c_, "estop", "", "tab-b");
  EXPECT_EQ(b_stops->status, 202);

  // b forces: a is told in its next response, and can no longer reset.
  auto forced = post(*c_, "take_control", R"({"force": true})", "tab-b");
  ASSERT_EQ(forced->status, 200);
  EXPECT_EQ(body_of(forced)["previous"], "tab-a");
  EXPECT_EQ(body_of(forced)["forced"], true);
  const json a_status = body_of(c_->Get("/api/status", {{"X-Evtr-Client", "tab-a"}}));
  EXPECT_EQ(a_status["notice"], "control taken by 'tab-b' (forced)");
  EXPECT_EQ(a_status["control"]["holder"], "tab-b");
  EXPECT_EQ(a_status["control"]["you"], false);
  EXPECT_EQ(post(*c_, "reset", "", "tab-a")->status, 409);

  // b goes silent (1 s here): a takes it back without force.
  std::this_thread::sleep_for(std::chrono::microseconds(kSilenceUs + 200'000));
  auto back = post(*c_, "take_control", "", "tab-a");
  ASSERT_EQ(back->status, 200) << back->body;
  EXPECT_EQ(body_of(back)["previous"], "tab-b");
  auto reset = post(*c_, "reset", "", "tab-a");
  EXPECT_EQ(reset->status, 202) << reset->body;
  // release: then nobody.
  EXPECT_EQ(post(*c_, "release_control", "", "tab-b")->status, 409);
  EXPECT_EQ(post(*c_, "release_control", "", "tab-a")->status, 200);
  EXPECT_TRUE(body_of(c_->Get("/api/status"))["control"]["holder"].is_null());
}

TEST_F(ServerApi, TheRuntimesRefusalsAre409And404WithItsReason) {
  ASSERT_EQ(post(*c_, "take_control", "", "tab-a")->status, 200);
  auto pause = post(*c_, "pause", "", "tab-a");
  EXPECT_EQ(pause->status, 409);
  EXPECT_EQ(body_of(pause)["error"], "pause: not allowed while idle");
  auto missing = post(*c_, "repeat_start", R"({"map": "nope"})", "tab-a");
  EXPECT_EQ(missing->status, 404);
  EXPECT_NE(body_of(missing)["error"].get<std::string>().find("no map 'nope'"), std::string::npos);
  auto setting = post(*c_, "set_param", R"({"key": "frames.binning", "value": 2})", "tab-a");
  EXPECT_EQ(setting->status, 400) << setting->body;
  auto applied = post(*c_, "set_param", R"({"key": "repeat.g_theta", "value": 0.005})", "tab-a");
  EXPECT_EQ(applied->status, 202) << applied->body;
  EXPECT_EQ(s_->runtime->config().repeat.g_theta, 0.005);
  auto config = c_->Get("/api/config");
  ASSERT_TRUE(config);
  EXPECT_EQ(config->status, 200);
  EXPECT_NE(config->body.find("g_theta: 0.005"), std::string::npos) << config->body.substr(0, 400);
}

TEST_F(ServerApi, MapPathsStayInsideTheMapsFolder) {
  const fs::path maps = s_->runtime->maps_dir();
  fs::create_directories(maps / "framed" / "frames");
  const BinaryFrame frame{4, 2, {1, 0, 0, 1, 0, 1, 1, 0}};
  ASSERT_TRUE(write_frame_png(frame.view(), maps / "framed" / frame_file_name(0)));
  fs::create_directories(s_->dir / "outside" / "frames");
  ASSERT_TRUE(write_frame_png(frame.view(), s_->dir / "outside" / frame_file_name(0)));
  fs::create_directory_symlink(s_->dir / "outside", maps / "escape");

  auto png = c_->Get("/api/maps/framed/nodes/0/frame.png");
  ASSERT_TRUE(png);
  EXPECT_EQ(png->status, 200);
  EXPECT_EQ(png->get_header_value("Content-Type"), "image/png");
  EXPECT_EQ(png->body.substr(1, 3), "PNG");
  for (const char* bad : {"/api/maps/../nodes/0/frame.png", "/api/maps/%2e%2e/nodes/0/frame.png", "/api/maps/%252e%252e/nodes/0/frame.png",
                          "/api/maps/framed/nodes/..%2f0/frame.png", "/api/maps/.hidden"}) {
    auto r = c_->Get(bad);
    ASSERT_TRUE(r) << bad;
    EXPECT_TRUE(r->status == 400 || r->status == 404) << bad << ": " << r->status;
    EXPECT_TRUE(body_of(r).contains("error")) << bad;
  }
  EXPECT_EQ(c_->Get("/api/maps/%2e%2e/nodes/0/frame.png")->status, 400);
  auto escape = c_->Get("/api/maps/escape/nodes/0/frame.png");
  EXPECT_EQ(escape->status, 403);
  EXPECT_EQ(body_of(escape)["error"], "map 'escape': leaves the maps folder");
  EXPECT_EQ(c_->Get("/api/maps/nosuch")->status, 404);
  EXPECT_EQ(c_->Get("/api/maps/framed/nodes/7/frame.png")->status, 404);
  // A folder that is not a map shows in the list with why, and its info is refused with why.
  const json list = body_of(c_->Get("/api/maps"));
  ASSERT_TRUE(list.is_array());
  bool listed = false;
  for (const json& m : list)
    if (m["name"] == "framed") {
      listed = true;
      EXPECT_FALSE(m["error"].get<std::string>().empty());
    }
  EXPECT_TRUE(listed) << list.dump();
  EXPECT_EQ(c_->Get("/api/maps/framed")->status, 409);
}

TEST_F(ServerApi, LiveEndpointsAndThePage) {
  auto frame = c_->Get("/api/live/frame.png");
  ASSERT_TRUE(frame);
  EXPECT_EQ(frame->status, 404) << "no frame before a teach or a repeat";
  EXPECT_NE(body_of(frame)["error"].get<std::string>().find("no live frame yet"), std::string::npos);
  EXPECT_EQ(c_->Get("/api/live/curves")->body, "null");
  EXPECT_TRUE(body_of(c_->Get("/api/log"))["log"].is_array());
  auto css = c_->Get("/vendor/uPlot.min.css");
  ASSERT_TRUE(css);
  EXPECT_EQ(css->status, 200);
  EXPECT_GT(css->body.size(), 1000u);
}

TEST_F(ServerApi, ATeachStartedAndAbortedThroughTheApi) {
  ASSERT_EQ(post(*c_, "take_control", "", "tab-a")->status, 200);
  auto start = post(*c_, "teach_start", R"({"map": "api-teach"})", "tab-a");
  ASSERT_EQ(start->status, 202) << start->body;
  EXPECT_EQ(body_of(start)["command"], json({{"map", "api-teach"}, {"teleop", false}}));
  httplib::Client stream_client("127.0.0.1", s_->server->port());
  const json teaching = read_stream(stream_client, {}, 400, [](const json& j) { return j["state"] == "teaching" && j["nodes"] >= 2; });
  ASSERT_EQ(teaching["state"], "teaching") << teaching.dump().substr(0, 400);
  EXPECT_EQ(teaching["map"], "api-teach");
  EXPECT_FALSE(teaching["frame"].is_null());
  auto live = c_->Get("/api/live/frame.png");
  ASSERT_EQ(live->status, 200);
  EXPECT_EQ(live->body.substr(1, 3), "PNG");
  EXPECT_EQ(post(*c_, "teach_start", R"({"map": "other"})", "tab-a")->status, 409) << "one run at a time";
  ASSERT_EQ(post(*c_, "abort", "", "tab-b")->status, 202) << "anyone may stop the robot";
  const json idle = read_stream(stream_client, {}, 200, [](const json& j) { return j["state"] == "idle"; });
  EXPECT_EQ(idle["state"], "idle");
  auto info = c_->Get("/api/maps/api-teach");
  ASSERT_EQ(info->status, 200) << info->body;
  EXPECT_GE(body_of(info)["nodes"].get<int>(), 2);
  auto nodes = body_of(c_->Get("/api/maps/api-teach/nodes"));
  ASSERT_TRUE(nodes.is_array());
  ASSERT_GE(nodes.size(), 2u);
  EXPECT_EQ(nodes[0]["id"], 0);
  EXPECT_EQ(c_->Get("/api/maps/api-teach/nodes/1/frame.png")->status, 200);
}

// The server's threads run ServerOptions::nicer (10) steps nicer than the process, so the
// runtime's threads get the CPU first under load.
TEST_F(ServerApi, ItsThreadsRunNicerThanTheRuntimes) {
  ASSERT_EQ(c_->Get("/api/status")->status, 200);  // a pool thread has served a request
  const auto nice_of = [](const fs::path& stat) {
    std::ifstream in(stat);
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    std::istringstream fields(text.substr(text.rfind(')') + 2));
    std::string f;
    for (int i = 3; i <= 19 && fields >> f; ++i) {
    }
    return std::stoi(f);  // field 19: nice
  };
  const int process = nice_of("/proc/self/stat");
  int nicer = 0, same = 0;
  for (const auto& task : fs::directory_iterator("/proc/self/task")) {
    const int n = nice_of(task.path() / "stat");
    if (n == std::min(process + 10, 19)) ++nicer;
    if (n == process) ++same;
  }
  EXPECT_GE(nicer, 3) << "the listener, the publisher and the pool thread that answered";
  EXPECT_GE(same, 2) << "the test's own thread and the runtime's stay as they were";
}

TEST(ServerLimits, StreamsPastTheCapAre503) {
  auto s = serve(2);
  ASSERT_TRUE(s && s->server);
  const int port = s->server->port();
  std::atomic<bool> release{false};
  std::atomic<int> started{0};
  std::vector<std::thread> holders;
  for (int i = 0; i < 2; ++i)
    holders.emplace_back([&] {
      httplib::Client c("127.0.0.1", port);
      c.set_read_timeout(10, 0);
      bool counted = false;
      c.Get("/api/stream", [&](const char*, std::size_t) {
        if (!counted) {
          counted = true;
          started.fetch_add(1);
          started.notify_all();
        }
        return !release.load();
      });
    });
  // Wait for both streams' first bytes (each comes within 1/20 s).
  for (int n = started.load(); n < 2; n = started.load()) started.wait(n);
  EXPECT_EQ(s->server->open_streams(), 2u);
  httplib::Client c("127.0.0.1", port);
  auto third = c.Get("/api/stream");
  ASSERT_TRUE(third);
  EXPECT_EQ(third->status, 503);
  EXPECT_NE(body_of(third)["error"].get<std::string>().find("2 streams are open"), std::string::npos);
  EXPECT_EQ(c.Get("/api/status")->status, 200) << "requests are still served beside the streams";
  release = true;
  for (auto& t : holders) t.join();
}

TEST(ServerLimits, ANonLoopbackBindNeedsAGivenToken) {
  test::TempDir dir;
  auto world = sim::load_world(fs::path(EVTR_SOURCE_DIR) / "assets/worlds/smoke.yaml");
  ASSERT_TRUE(world);
  app::RuntimeOptions o;
  o.devices = app::parse_devices("sim:smoke", "").value();
  o.world = std::move(*world);
  o.maps = dir / "maps";
  o.runs = dir / "runs";
  SteadyClock clock;
  auto rt = app::Runtime::make(app::Config{}, std::move(o), clock);
  ASSERT_TRUE(rt);
  ServerOptions so;
  so.bind = "0.0.0.0";
  so.port = 0;
  so.token = Token{generate_token(), TokenSource::generated};
  auto refused = Server::make(**rt, so);  // refused before anything is bound
  ASSERT_FALSE(refused);
  EXPECT_NE(refused.error().message.find("not a loopback address"), std::string::npos) << refused.error().message;
  so.bind = "127.0.0.1";
  so.token = Token{"short", TokenSource::argument};
  EXPECT_FALSE(Server::make(**rt, so));
}

}  // namespace
}  // namespace evtr::web
