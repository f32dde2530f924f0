// The server's security checks: tokens, binds, Authorization, Origin and Host, client ids, and
// names that become paths under the maps folder (on a real folder with real symlinks).

#include <chrono>
#include <filesystem>
#include <fstream>
#include <set>
#include <string>

#include <gtest/gtest.h>

#include "evtr/map/map_store.hpp"
#include "evtr/web/security.hpp"
#include "temp_dir.hpp"

namespace evtr::web {
namespace {
namespace fs = std::filesystem;

void write(const fs::path& p, const std::string& text) {
  fs::create_directories(p.parent_path());
  std::ofstream(p, std::ios::binary) << text;
}

TEST(Token, ConstantTimeComparisonIsAComparison) {
  EXPECT_TRUE(tokens_equal("0123456789abcdef", "0123456789abcdef"));
  EXPECT_TRUE(tokens_equal("", ""));
  EXPECT_FALSE(tokens_equal("0123456789abcdef", "0123456789abcdeF"));
  EXPECT_FALSE(tokens_equal("0123456789abcdef", "1123456789abcdef"));
  EXPECT_FALSE(tokens_equal("0123456789abcdef", "0123456789abcde"));
  EXPECT_FALSE(tokens_equal("0123456789abcde", "0123456789abcdef"));
  EXPECT_FALSE(tokens_equal("abc", std::string("abc\0", 4)));  // a trailing NUL is not nothing
  EXPECT_FALSE(tokens_equal("", "a"));
}

TEST(Token, GeneratedTokensAre128BitHexAndDiffer) {
  std::set<std::string> seen;
  for (int i = 0; i < 64; ++i) {
    const std::string t = generate_token();
    ASSERT_EQ(t.size(), 32u) << t;
    for (const char c : t) EXPECT_TRUE((c >= '0' && c <= '9') || (c >= 'a' && c <= 'f')) << t;
    EXPECT_TRUE(check_token(t, "generated").has_value());
    seen.insert(t);
  }
  EXPECT_EQ(seen.size(), 64u) << "random_device repeated a 128-bit token";
}

TEST(Token, SourcesAndTheirOrder) {
  test::TempDir dir;
  write(dir / "token", "file-token-0123456789\n");
  // The file, when given.
  auto f = resolve_token({dir / "token", std::nullopt}, "env-token-0123456789");
  ASSERT_TRUE(f.has_value()) << f.error().message;
  EXPECT_EQ(f->value, "file-token-0123456789");
  EXPECT_EQ(f->source, TokenSource::file);
  // --token over the environment.
  auto a = resolve_token({std::nullopt, "arg-token-0123456789"}, "env-token-0123456789");
  ASSERT_TRUE(a.has_value());
  EXPECT_EQ(a->value, "arg-token-0123456789");
  EXPECT_EQ(a->source, TokenSource::argument);
  // The environment, when no option.
  auto e = resolve_token({}, "env-token-0123456789");
  ASSERT_TRUE(e.has_value());
  EXPECT_EQ(e->value, "env-token-0123456789");
  EXPECT_EQ(e->source, TokenSource::environment);
  // Nothing (or an empty EVTR_TOKEN): generated.
  for (const char* env : {static_cast<const char*>(nullptr), ""}) {
    auto g = resolve_token({}, env);
    ASSERT_TRUE(g.has_value());
    EXPECT_EQ(g->source, TokenSource::generated);
    EXPECT_EQ(g->value.size(), 32u);
  }
  EXPECT_EQ(to_string(TokenSource::environment), "EVTR_TOKEN");
}

TEST(Token, BadTokensAreRefusedNamingTheSource) {
  test::TempDir dir;
  const auto message = [](const Result<Token>& r) { return r ? std::string() : r.error().message; };
  auto both = resolve_token({dir / "token", "arg-token-0123456789"}, nullptr);
  EXPECT_NE(message(both).find("not both"), std::string::npos) << message(both);
  auto missing = resolve_token({dir / "absent", std::nullopt}, nullptr);
  EXPECT_NE(message(missing).find("--token-file " + (dir / "absent").string()), std::string::npos) << message(missing);
  write(dir / "empty", "\n\n");
  EXPECT_NE(message(resolve_token({dir / "empty", std::nullopt}, nullptr)).find("empty"), std::string::npos);
  write(dir / "short", "abc\n");
  EXPECT_NE(message(resolve_token({dir / "short", std::nullopt}, nullptr)).find("fewer than 16"), std::string::npos);
  write(dir / "spaced", "abcdefgh ijklmnopq\n");
  EXPECT_NE(message(resolve_token({dir / "spaced", std::nullopt}, nullptr)).find("visible ASCII"), std::string::npos);
  write(dir / "big", std::string(5000, 'a'));
  EXPECT_NE(message(resolve_token({dir / "big", std::nullopt}, nullptr)).find("larger than 4 KiB"), std::string::npos);
  EXPECT_NE(message(resolve_token({dir.path(), std::nullopt}, nullptr)).find("not a readable file"), std::string::npos);
  EXPECT_NE(message(resolve_token({std::nullopt, "short"}, nullptr)).find("--token:"), std::string::npos);
  EXPECT_NE(message(resolve_token({}, "short")).find("EVTR_TOKEN:"), std::string::npos);
  EXPECT_NE(message(resolve_token({std::nullopt, std::string(257, 'a')}, nullptr)).find("more than 256"), std::string::npos);
  // A token with CR LF from a Windows editor is read without them.
  write(dir / "crlf", "windows-token-0123456789\r\n");
  auto crlf = resolve_token({dir / "crlf", std::nullopt}, nullptr);
  ASSERT_TRUE(crlf.has_value());
  EXPECT_EQ(crlf->value, "windows-token-0123456789");
}

TEST(Bind, LoopbackAddresses) {
  for (const char* h : {"127.0.0.1", "127.0.0.2", "127.255.255.254", "127.1.2.3", "::1", "[::1]", "localhost", "LocalHost",
                        "0:0:0:0:0:0:0:1", "::ffff:127.0.0.1"})
    EXPECT_TRUE(is_loopback(h)) << h;
  for (const char* h : {"0.0.0.0", "::", "128.0.0.1", "126.255.255.255", "10.0.0.1", "192.168.1.5", "1.2.3.4", "", "127.0.0.1.example.com",
                        "localhost.example.com", "127.0.0", "127.0.0.256", "::2", "[::1", "::ffff:10.0.0.1", "localhost:8080",
                        "example.com"})
    EXPECT_FALSE(is_loopback(h)) << h;
  EXPECT_FALSE(is_loopback(std::string(200, '1')));
}

TEST(Bind, NonLoopbackNeedsAGivenToken) {
  EXPECT_TRUE(check_bind("127.0.0.1", TokenSource::generated).has_value());
  EXPECT_TRUE(check_bind("::1", TokenSource::generated).has_value());
  auto refused = check_bind("0.0.0.0", TokenSource::generated);
  ASSERT_FALSE(refused.has_value());
  EXPECT_EQ(refused.error().message, "--bind 0.0.0.0 is not a loopback address: give a token (--token-file, EVTR_TOKEN or --token)");
  for (const TokenSource s : {TokenSource::file, TokenSource::environment, TokenSource::argument})
    EXPECT_TRUE(check_bind("0.0.0.0", s).has_value()) << to_string(s);
}

TEST(Authorization, BearerToken) {
  const std::string token = "0123456789abcdef0123456789abcdef";
  EXPECT_EQ(check_authorization("Bearer " + token, token), Authorisation::ok);
  EXPECT_EQ(check_authorization("bearer " + token, token), Authorisation::ok);  // the scheme is case-insensitive (RFC 9110)
  EXPECT_EQ(check_authorization(std::nullopt, token), Authorisation::missing);
  EXPECT_EQ(check_authorization("", token), Authorisation::missing);
  EXPECT_EQ(check_authorization("Bearer ", token), Authorisation::missing);
  EXPECT_EQ(check_authorization("Basic dXNlcjpwYXNz", token), Authorisation::missing);
  EXPECT_EQ(check_authorization(token, token), Authorisation::missing);
  EXPECT_EQ(check_authorization("Bearer " + token + "0", token), Authorisation::wrong);
  EXPECT_EQ(check_authorization("Bearer x", token), Authorisation::wrong);
  EXPECT_EQ(check_authorization("Bearer  " + token, token), Authorisation::wrong);
}

TEST(Origin, LoopbackBind) {
  const OriginPolicy p("127.0.0.1", 8080);
  for (const char* host : {"127.0.0.1:8080", "localhost:8080", "LOCALHOST:8080", "[::1]:8080", "127.0.0.2:8080"})
    EXPECT_TRUE(p.host_allowed(host)) << host;
  // A DNS name rebound to 127.0.0.1 arrives with its own name; the wrong port is another server.
  for (const char* host : {"evil.example:8080", "127.0.0.1:8081", "127.0.0.1", "localhost", "", "[::1", "::1:8080",
                           "127.0.0.1:", "127.0.0.1:99999", "127.0.0.1:80a", "127.0.0.1@evil:8080"})
    EXPECT_FALSE(p.host_allowed(host)) << host;
  // Scripts send no Origin.
  EXPECT_TRUE(p.origin_allowed(std::nullopt, "127.0.0.1:8080"));
  // The page's own origin, however the operator typed the address.
  EXPECT_TRUE(p.origin_allowed("http://127.0.0.1:8080", "127.0.0.1:8080"));
  EXPECT_TRUE(p.origin_allowed("http://localhost:8080", "localhost:8080"));
  EXPECT_TRUE(p.origin_allowed("HTTP://LocalHost:8080", "localhost:8080"));
  EXPECT_TRUE(p.origin_allowed("http://[::1]:8080", "[::1]:8080"));
  // Another site, another scheme, another port, an opaque origin, a path: refused.
  for (const char* origin : {"http://evil.example", "http://evil.example:8080", "https://127.0.0.1:8080", "http://127.0.0.1:8081",
                             "http://localhost:8080", "null", "", "http://", "http://127.0.0.1:8080/", "file://", "127.0.0.1:8080"})
    EXPECT_FALSE(p.origin_allowed(origin, "127.0.0.1:8080")) << origin;
  // Rebinding: the Origin matches the Host, but the Host is not ours.
  EXPECT_FALSE(p.origin_allowed("http://evil.example:8080", "evil.example:8080"));
}

TEST(Origin, NonLoopbackBindIsSameOrigin) {
  const OriginPolicy p("0.0.0.0", 8080);
  EXPECT_TRUE(p.host_allowed("robot.lab:8080"));  // the token guards every request there
  EXPECT_TRUE(p.origin_allowed(std::nullopt, "robot.lab:8080"));
  EXPECT_TRUE(p.origin_allowed("http://robot.lab:8080", "robot.lab:8080"));
  EXPECT_TRUE(p.origin_allowed("http://robot.lab", "robot.lab:80"));
  EXPECT_FALSE(p.origin_allowed("http://evil.example", "robot.lab:8080"));
  EXPECT_FALSE(p.origin_allowed("http://robot.lab:8081", "robot.lab:8080"));
  EXPECT_FALSE(p.origin_allowed("http://robot.lab:8080", ""));
}

// A maps folder with one map and escape routes out of it: symlinked map, symlinked frames, a
// sibling folder whose name starts like the maps folder's.
class MapPaths : public ::testing::Test {
 protected:
  void SetUp() override {
    maps_ = dir_ / "maps";
    write(maps_ / "smoke" / frame_file_name(42), "png");
    write(maps_ / "smoke" / "map.yaml", "format: 1\n");
    write(dir_ / "outside" / frame_file_name(7), "secret");
    write(dir_ / "maps-old" / "m" / "map.yaml", "format: 1\n");
    fs::create_directories(maps_ / "linked" / "frames");
    fs::create_directory_symlink(dir_ / "outside", maps_ / "escape");           // a map that is a symlink out
    fs::create_directory_symlink(maps_ / "smoke", maps_ / "alias");             // a symlink to a map inside: fine
    fs::create_symlink(dir_ / "outside" / frame_file_name(7), maps_ / "linked" / frame_file_name(7));  // one frame out
    write(maps_ / "framesout" / "map.yaml", "format: 1\n");
    fs::create_directory_symlink(dir_ / "outside" / "frames", maps_ / "framesout" / "frames");  // all frames out
  }
  test::TempDir dir_;
  fs::path maps_;
};

TEST_F(MapPaths, AMapInsideTheFolder) {
  auto m = map_folder(maps_, "smoke");
  ASSERT_TRUE(m.has_value()) << m.error().message;
  EXPECT_EQ(*m, fs::canonical(maps_ / "smoke"));
  auto alias = map_folder(maps_, "alias");
  ASSERT_TRUE(alias.has_value()) << alias.error().message;
  EXPECT_EQ(*alias, fs::canonical(maps_ / "smoke"));
  auto f = node_frame_file(maps_, "smoke", "42");
  ASSERT_TRUE(f.has_value()) << f.error().message;
  EXPECT_EQ(*f, fs::canonical(maps_ / "smoke" / "frames" / "000042.png"));
  EXPECT_EQ(*node_frame_file(maps_, "smoke", "000042"), *f);
  // A relative maps folder works as well (the default is "maps" in the working directory).
  const fs::path cwd = fs::current_path();
  fs::current_path(dir_.path());
  auto rel = node_frame_file("maps", "smoke", "42");
  fs::current_path(cwd);
  ASSERT_TRUE(rel.has_value()) << rel.error().message;
  EXPECT_EQ(*rel, *f);
}

TEST_F(MapPaths, NamesThatArePathsAre400) {
  using namespace std::string_literals;
  for (const std::string& name : {".."s, "../outside"s, "/etc"s, "a/b"s, "%2e%2e"s, "..%2f"s, "%252e%252e"s, "."s, ""s, "smoke/../.."s,
                                  "smoke\0"s, "smoke\\.."s, "~"s}) {
    auto m = map_folder(maps_, name);
    ASSERT_FALSE(m.has_value()) << name;
    EXPECT_EQ(m.error().status, 400) << name;
    EXPECT_EQ(m.error().field, "map");
    EXPECT_NE(m.error().message.find("map name"), std::string::npos) << m.error().message;
  }
}

TEST_F(MapPaths, SymlinksOutAre403) {
  auto m = map_folder(maps_, "escape");
  ASSERT_FALSE(m.has_value());
  EXPECT_EQ(m.error().status, 403);
  EXPECT_NE(m.error().message.find("leaves the maps folder"), std::string::npos) << m.error().message;
  EXPECT_EQ(m.error().message.find(dir_.path().string()), std::string::npos) << "the message must not tell where the link points";
  auto frame = node_frame_file(maps_, "linked", "7");
  ASSERT_FALSE(frame.has_value());
  EXPECT_EQ(frame.error().status, 403);
  auto frames = node_frame_file(maps_, "framesout", "7");
  ASSERT_FALSE(frames.has_value());
  EXPECT_EQ(frames.error().status, 403);
  // "maps-old" beside "maps" shares its name's start, not its folder.
  auto sibling = inside_folder(maps_, dir_ / "maps-old" / "m", "sibling");
  ASSERT_FALSE(sibling.has_value());
  EXPECT_EQ(sibling.error().status, 403);
  // The maps folder itself is not inside itself.
  EXPECT_FALSE(inside_folder(maps_, maps_, "maps").has_value());
  EXPECT_FALSE(inside_folder(maps_, maps_ / "smoke" / ".." / "..", "up").has_value());
}

TEST_F(MapPaths, AbsentMapsAndNodesAre404) {
  auto m = map_folder(maps_, "nosuch");
  ASSERT_FALSE(m.has_value());
  EXPECT_EQ(m.error().status, 404);
  EXPECT_NE(m.error().message.find("nosuch"), std::string::npos);
  auto n = node_frame_file(maps_, "smoke", "43");
  ASSERT_FALSE(n.has_value());
  EXPECT_EQ(n.error().status, 404);
  EXPECT_EQ(n.error().field, "node");
}

TEST_F(MapPaths, NodeIdsAreDecimal) {
  EXPECT_EQ(parse_node_id("0").value(), 0u);
  EXPECT_EQ(parse_node_id("999999999").value(), 999'999'999u);
  for (const char* bad : {"", "-1", "+1", "1e3", "0x10", "1234567890", "12a", " 1", "..", "%31", "../000042"}) {
    auto id = parse_node_id(bad);
    ASSERT_FALSE(id.has_value()) << bad;
    EXPECT_EQ(id.error().status, 400) << bad;
  }
  EXPECT_EQ(node_frame_file(maps_, "smoke", "../42").error().status, 400);
  EXPECT_EQ(node_frame_file(maps_, "..", "42").error().status, 400);
}

}  // namespace
}  // namespace evtr::web
