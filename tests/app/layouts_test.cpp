// Saved dashboard layouts (issue 10): app::LayoutStore on its own (shape, limits, persistence
// across restarts, a corrupt file moved aside) and behind the real HttpServer (CRUD over HTTP,
// who may write, the body limit, bad names), and shared/layout.schema.json agreeing with the
// store on what a layout is.

#include "app/layout_store.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "base/log.h"
#include "config/json_schema.h"
#include "net/http_client.h"
#include "net/server_fixture.h"

namespace rovdepth::app {
namespace {

using nlohmann::json;
namespace fs = std::filesystem;
using net::Role;

constexpr int64_t kUnixTime = 1797500000;

json Layout(int panels = 1) {
  json dock = {{"grid", {{"root", {{"type", "branch"}, {"data", json::array()}}}}},
               {"panels", json::object()}};
  for (int i = 0; i < panels; ++i)
    dock["panels"]["p" + std::to_string(i)] = {{"id", "p" + std::to_string(i)},
                                               {"contentComponent", "overlay"}};
  return {{"version", 1}, {"dock", dock}};
}

class LayoutStoreTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    directory_ = fs::temp_directory_path() /
                 ("rovdepth_layouts_" + std::to_string(::getpid()) + "_" + info->name());
    fs::remove_all(directory_);
    log::SetSink([this](std::string_view line) { log_ += std::string(line) + "\n"; });
  }
  void TearDown() override {
    log::SetSink({});
    fs::remove_all(directory_);
  }
  LayoutStore Store() {
    return LayoutStore(directory_, [this] { return now_; });
  }
  fs::path directory_;
  int64_t now_ = kUnixTime;
  std::string log_;
};

TEST_F(LayoutStoreTest, CreateReadReplaceListDelete) {
  LayoutStore store = Store();
  EXPECT_EQ(store.Layouts(), json({{"layouts", json::array()}}));
  net::ApiAnswer put = store.PutLayout("dive-1", Layout(2), Role::kPilot);
  EXPECT_EQ(put.status, 201);
  EXPECT_EQ(put.body, json({{"name", "dive-1"}, {"saved_unix_s", kUnixTime}}));
  EXPECT_EQ(store.GetLayout("dive-1").body, Layout(2));  // as saved
  now_ += 60;
  put = store.PutLayout("dive-1", Layout(3), Role::kPilot);
  EXPECT_EQ(put.status, 200);  // replaced
  EXPECT_EQ(put.body["saved_unix_s"], kUnixTime + 60);
  EXPECT_EQ(store.GetLayout("dive-1").body, Layout(3));
  EXPECT_EQ(store.PutLayout("a-first", Layout(), Role::kPilot).status, 201);
  EXPECT_EQ(store.Layouts(), json({{"layouts",
                                    {{{"name", "a-first"}, {"saved_unix_s", kUnixTime + 60}},
                                     {{"name", "dive-1"}, {"saved_unix_s", kUnixTime + 60}}}}}));
  EXPECT_EQ(store.DeleteLayout("dive-1", Role::kPilot).status, 204);
  EXPECT_EQ(store.GetLayout("dive-1").status, 404);
  EXPECT_EQ(store.DeleteLayout("dive-1", Role::kPilot).status, 404);
  EXPECT_EQ(store.GetLayout("never").body["error"]["code"], "not_found");
}

TEST_F(LayoutStoreTest, ObserversMayNotWrite) {
  LayoutStore store = Store();
  ASSERT_EQ(store.PutLayout("x", Layout(), Role::kPilot).status, 201);
  EXPECT_EQ(store.PutLayout("y", Layout(), Role::kObserver).status, 403);
  EXPECT_EQ(store.DeleteLayout("x", Role::kObserver).status, 403);
  EXPECT_EQ(store.size(), 1u);
}

TEST_F(LayoutStoreTest, WrongShapesAre422NamingWhatIsWrong) {
  LayoutStore store = Store();
  struct Case {
    json document;
    const char* path;
  } cases[] = {
      {json::array({1}), ""},
      {json("layout"), ""},
      {json({{"dock", json::object()}}), "/version"},
      {json({{"version", 2}, {"dock", json::object()}}), "/version"},
      {json({{"version", "1"}, {"dock", json::object()}}), "/version"},
      {json({{"version", 1.5}, {"dock", json::object()}}), "/version"},
      {json({{"version", 1}}), "/dock"},
      {json({{"version", 1}, {"dock", json::array()}}), "/dock"},
      {json({{"version", 1}, {"dock", json::object()}, {"theme", "dark"}}), "/theme"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.document.dump());
    const net::ApiAnswer answer = store.PutLayout("bad", c.document, Role::kPilot);
    EXPECT_EQ(answer.status, 422);
    EXPECT_EQ(answer.body["error"]["code"], "invalid_layout");
    ASSERT_TRUE(answer.body["error"]["problems"].is_array());
    EXPECT_EQ(answer.body["error"]["problems"][0]["path"], c.path);
    EXPECT_FALSE(answer.body["error"]["problems"][0]["expected"].get<std::string>().empty());
    EXPECT_NE(answer.body["error"]["message"].get<std::string>().find("not saved"),
              std::string::npos);
  }
  // Every problem at once; a big value is named by its type, never echoed.
  const json both = {{"version", 0}, {"dock", std::string(5000, 'x')}};
  const net::ApiAnswer answer = store.PutLayout("bad", both, Role::kPilot);
  ASSERT_EQ(answer.body["error"]["problems"].size(), 2u);
  EXPECT_LT(answer.body.dump().size(), 1000u);
  EXPECT_EQ(store.size(), 0u);
}

TEST_F(LayoutStoreTest, TooLargeIs413AndBadNamesAre404) {
  LayoutStore store = Store();
  json big = Layout();
  big["dock"]["filler"] = std::string(LayoutStore::kMaxDocumentBytes, 'x');
  const net::ApiAnswer answer = store.PutLayout("big", big, Role::kPilot);
  EXPECT_EQ(answer.status, 413);
  EXPECT_EQ(answer.body["error"]["code"], "layout_too_large");
  // Just under the limit is fine.
  json fits = Layout();
  fits["dock"]["filler"] = "";
  fits["dock"]["filler"] = std::string(LayoutStore::kMaxDocumentBytes - fits.dump().size(), 'x');
  ASSERT_EQ(fits.dump().size(), LayoutStore::kMaxDocumentBytes);
  EXPECT_EQ(store.PutLayout("fits", fits, Role::kPilot).status, 201);
  for (const char* name : {"", "a/b", "with space", "é"}) {
    EXPECT_EQ(store.PutLayout(name, Layout(), Role::kPilot).status, 404) << name;
  }
  EXPECT_EQ(store.PutLayout(std::string(65, 'a'), Layout(), Role::kPilot).status, 404);
  EXPECT_EQ(store.PutLayout(std::string(64, 'a'), Layout(), Role::kPilot).status, 201);
}

// The 65th name gets 409 too_many_layouts and changes nothing; replacing one of the 64 still
// works, and after a delete there is room again.
TEST_F(LayoutStoreTest, AtMost64Layouts) {
  LayoutStore store = Store();
  for (size_t i = 0; i < LayoutStore::kMaxLayouts; ++i)
    ASSERT_EQ(store.PutLayout("l" + std::to_string(i), Layout(), Role::kPilot).status, 201) << i;
  const net::ApiAnswer full = store.PutLayout("one-more", Layout(), Role::kPilot);
  EXPECT_EQ(full.status, 409);
  EXPECT_EQ(full.body["error"]["code"], "too_many_layouts");
  EXPECT_NE(full.body["error"]["message"].get<std::string>().find("64"), std::string::npos);
  EXPECT_EQ(store.size(), 64u);
  EXPECT_EQ(store.GetLayout("one-more").status, 404);
  EXPECT_EQ(store.PutLayout("l7", Layout(4), Role::kPilot).status, 200);
  ASSERT_EQ(store.DeleteLayout("l0", Role::kPilot).status, 204);
  EXPECT_EQ(store.PutLayout("one-more", Layout(), Role::kPilot).status, 201);
}

TEST_F(LayoutStoreTest, LayoutsSurviveARestartAndTheFileIsWhole) {
  {
    LayoutStore store = Store();
    ASSERT_EQ(store.PutLayout("fine", Layout(2), Role::kPilot).status, 201);
    ASSERT_EQ(store.PutLayout("approach", Layout(3), Role::kPilot).status, 201);
    ASSERT_EQ(store.DeleteLayout("approach", Role::kPilot).status, 204);
  }
  now_ += 3600;
  LayoutStore again = Store();
  EXPECT_EQ(again.Layouts(),
            json({{"layouts", {{{"name", "fine"}, {"saved_unix_s", kUnixTime}}}}}));
  EXPECT_EQ(again.GetLayout("fine").body, Layout(2));
  // Only the state file: no temporary left behind.
  int files = 0;
  for (const auto& entry : fs::directory_iterator(directory_)) {
    ++files;
    EXPECT_EQ(entry.path().filename(), "layouts.json");
  }
  EXPECT_EQ(files, 1);
  const json saved = json::parse(std::ifstream(directory_ / "layouts.json"));
  EXPECT_EQ(saved["format"], 1);
  EXPECT_EQ(saved["layouts"][0]["document"], Layout(2));
}

TEST_F(LayoutStoreTest, ACorruptFileIsMovedAsideAndTheStoreStartsEmpty) {
  for (const char* text : {"{not json", R"({"format": 1, "layouts": {}})",
                           R"({"format": 1, "layouts": [{"name": "x", "saved_unix_s": 1,
                               "document": {"version": 9, "dock": {}}}]})",
                           R"({"format": 1, "layouts": [{"name": "a b", "saved_unix_s": 1,
                               "document": {"version": 1, "dock": {}}}]})"}) {
    SCOPED_TRACE(text);
    fs::remove_all(directory_);
    fs::create_directories(directory_);
    std::ofstream(directory_ / "layouts.json") << text;
    log_.clear();
    LayoutStore store = Store();
    EXPECT_EQ(store.size(), 0u);
    EXPECT_FALSE(fs::exists(directory_ / "layouts.json"));
    const fs::path aside = directory_ / ("layouts.json.corrupt-" + std::to_string(kUnixTime));
    ASSERT_TRUE(fs::exists(aside));
    std::ifstream kept(aside);
    EXPECT_EQ(std::string(std::istreambuf_iterator<char>(kept), {}), text);  // kept as it was
    EXPECT_NE(log_.find("moved aside"), std::string::npos) << log_;
    // And the store works on.
    EXPECT_EQ(store.PutLayout("new", Layout(), Role::kPilot).status, 201);
    EXPECT_EQ(Store().size(), 1u);
  }
}

// shared/layout.schema.json and LayoutStore::Problems agree on every case (the schema is for
// the page and the OpenAPI document; the store is what refuses).
TEST_F(LayoutStoreTest, TheSharedSchemaAgreesWithTheStore) {
  std::ifstream file(std::string(ROVDEPTH_SOURCE_DIR) + "/shared/layout.schema.json");
  auto compiled = config::JsonSchema::Compile(json::parse(file));
  ASSERT_TRUE(std::holds_alternative<config::JsonSchema>(compiled))
      << std::get<std::string>(compiled);
  const config::JsonSchema& schema = std::get<config::JsonSchema>(compiled);
  const json documents[] = {
      Layout(),
      Layout(5),
      json({{"version", 1}, {"dock", json::object()}}),
      json::array(),
      json(nullptr),
      json({{"dock", json::object()}}),
      json({{"version", 2}, {"dock", json::object()}}),
      json({{"version", "1"}, {"dock", json::object()}}),
      json({{"version", 1}}),
      json({{"version", 1}, {"dock", 7}}),
      json({{"version", 1}, {"dock", json::object()}, {"extra", true}}),
  };
  int accepted = 0;
  for (const json& document : documents) {
    SCOPED_TRACE(document.dump());
    const bool by_store = LayoutStore::Problems(document).empty();
    EXPECT_EQ(schema.Validate(document).empty(), by_store);
    accepted += by_store;
  }
  EXPECT_EQ(accepted, 3);
}

// ---- Over HTTP, with the real server and the real store ----

class LayoutRoutesTest : public net::testing::ServerTest {
 protected:
  static constexpr const char* kPilot = "pilot-token-0123456789abcdef";
  static constexpr const char* kObserver = "observer-token-0123456789abcdef";
  void SetUp() override {
    ServerTest::SetUp();
    options_.access.pilot_token = kPilot;
    options_.access.observer_token = kObserver;
    options_.access.open_reads = true;
    store_.emplace(base_ / "state", [] { return kUnixTime; });
    layouts_ = &*store_;
  }
  std::optional<net::testing::HttpResponse> Send(const std::string& method, const std::string& path,
                                                 const char* token, const std::string& body = {},
                                                 const char* type = "application/json") {
    std::string headers;
    if (token) headers += std::string("Authorization: Bearer ") + token + "\r\n";
    if (body.empty()) return net::testing::Request(port(), method, path, headers);
    headers += std::string("Content-Type: ") + type + "\r\n";
    return net::testing::RequestWithBody(port(), method, path, headers, body);
  }
  std::optional<LayoutStore> store_;
};

TEST_F(LayoutRoutesTest, CrudOverHttp) {
  StartServer();
  auto response = Send("PUT", "/api/v1/layouts/my-view", kPilot, Layout(2).dump());
  ASSERT_TRUE(response);
  EXPECT_EQ(response->status, 201) << response->body;
  EXPECT_EQ(response->Header("location"), "/api/v1/layouts/my-view");
  EXPECT_EQ(json::parse(response->body), json({{"name", "my-view"}, {"saved_unix_s", kUnixTime}}));
  response = Send("PUT", "/api/v1/layouts/my-view", kPilot, Layout(3).dump());
  EXPECT_EQ(response->status, 200);
  // Anybody may read (open reads here); the document comes back as saved.
  response = Send("GET", "/api/v1/layouts/my-view", nullptr);
  EXPECT_EQ(response->status, 200);
  EXPECT_EQ(response->Header("content-type"), "application/json");
  EXPECT_EQ(json::parse(response->body), Layout(3));
  response = Send("GET", "/api/v1/layouts", kObserver);
  EXPECT_EQ(json::parse(response->body),
            json({{"layouts", {{{"name", "my-view"}, {"saved_unix_s", kUnixTime}}}}}));
  response = Send("DELETE", "/api/v1/layouts/my-view", kPilot);
  EXPECT_EQ(response->status, 204);
  EXPECT_EQ(response->body, "");
  EXPECT_EQ(Send("GET", "/api/v1/layouts/my-view", nullptr)->status, 404);
  EXPECT_EQ(Send("DELETE", "/api/v1/layouts/my-view", kPilot)->status, 404);
}

TEST_F(LayoutRoutesTest, WritesNeedThePilot) {
  StartServer();
  EXPECT_EQ(Send("PUT", "/api/v1/layouts/x", kObserver, Layout().dump())->status, 403);
  EXPECT_EQ(Send("PUT", "/api/v1/layouts/x", nullptr, Layout().dump())->status, 401);
  ASSERT_EQ(Send("PUT", "/api/v1/layouts/x", kPilot, Layout().dump())->status, 201);
  EXPECT_EQ(Send("DELETE", "/api/v1/layouts/x", kObserver)->status, 403);
  EXPECT_EQ(Send("DELETE", "/api/v1/layouts/x", nullptr)->status, 401);
  EXPECT_EQ(store_->size(), 1u);
}

TEST_F(LayoutRoutesTest, RefusalsOverHttp) {
  StartServer();
  auto response = Send("PUT", "/api/v1/layouts/x", kPilot, R"({"version": 1, "dock": []})");
  EXPECT_EQ(response->status, 422);
  EXPECT_EQ(json::parse(response->body)["error"]["problems"][0]["path"], "/dock");
  response = Send("PUT", "/api/v1/layouts/x", kPilot, R"({"version": 1,)");
  EXPECT_EQ(response->status, 400);
  response = Send("PUT", "/api/v1/layouts/x", kPilot, Layout().dump(), "text/plain");
  EXPECT_EQ(response->status, 415);
  // More than 64 KiB: the server's body limit answers before the store sees it.
  json big = Layout();
  big["dock"]["filler"] = std::string(70 * 1024, 'x');
  response = Send("PUT", "/api/v1/layouts/x", kPilot, big.dump());
  EXPECT_EQ(response->status, 413);
  // A name that is no layout name, whatever the method.
  response = Send("PUT", "/api/v1/layouts/a%20b", kPilot, Layout().dump());
  EXPECT_EQ(response->status, 404);
  EXPECT_NE(json::parse(response->body)["error"]["message"].get<std::string>().find("layout"),
            std::string::npos);
  EXPECT_EQ(Send("GET", "/api/v1/layouts/" + std::string(65, 'a'), nullptr)->status, 404);
  EXPECT_EQ(Send("POST", "/api/v1/layouts/x", kPilot)->status, 405);
  EXPECT_EQ(Send("PATCH", "/api/v1/layouts", kPilot)->status, 405);
  EXPECT_EQ(store_->size(), 0u);
}

TEST_F(LayoutRoutesTest, SavedLayoutsSurviveAServerRestart) {
  StartServer();
  ASSERT_EQ(Send("PUT", "/api/v1/layouts/kept", kPilot, Layout(2).dump())->status, 201);
  StopServer();
  store_.reset();
  store_.emplace(base_ / "state", [] { return kUnixTime + 10; });
  layouts_ = &*store_;
  StartServer();
  const auto response = Send("GET", "/api/v1/layouts/kept", nullptr);
  ASSERT_TRUE(response);
  EXPECT_EQ(response->status, 200);
  EXPECT_EQ(json::parse(response->body), Layout(2));
}

}  // namespace
}  // namespace rovdepth::app
