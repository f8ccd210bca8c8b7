// What the gateway reads from browsers (web/requests.h), without a socket:
// paths, the add-target body, the WebSocket subscription. The hostile
// inputs once found to reach these parsers are here as regressions.
#include <gtest/gtest.h>

#include "net/limits.h"
#include "web/connection_limit.h"
#include "web/requests.h"

namespace motiontrack::web {
namespace {

TEST(WebRequests, PathsArePercentDecodedWithNulsKeptAndSplit) {
  EXPECT_EQ(percent_decode("/api/streams/cam%201"), "/api/streams/cam 1");
  EXPECT_EQ(percent_decode("/index.html%00.js"), std::string("/index.html\0.js", 15));
  EXPECT_EQ(percent_decode("/a%zz%4"), "/a%zz%4") << "a bad escape is kept as it is";
  EXPECT_EQ(percent_decode("/a+b"), "/a+b");
  EXPECT_EQ(split_path("/api/streams/a/"), (std::vector<std::string>{"api", "streams", "a"}));
  EXPECT_EQ(split_path("/api//x"), (std::vector<std::string>{"api", "", "x"}));
  EXPECT_TRUE(split_path("/").empty());
  EXPECT_TRUE(split_path("").empty());
}

TEST(WebRequests, AnAddTargetBodyBecomesACommand) {
  const auto r =
      parse_add_target(R"({"x": 10, "y": 20.5, "w": 30, "h": 40, "label": "van"})", "cam");
  ASSERT_TRUE(std::holds_alternative<net::CommandData>(r)) << std::get<std::string>(r);
  const auto& c = std::get<net::CommandData>(r);
  EXPECT_EQ(c.kind, net::CommandKind::AddTarget);
  EXPECT_EQ(c.stream_id, "cam");
  EXPECT_FLOAT_EQ(c.box.y, 20.5f);
  EXPECT_EQ(c.label, "van");
}

TEST(WebRequests, ABadAddTargetBodyIsRefusedNamingTheField) {
  const auto why = [](std::string_view body) {
    const auto r = parse_add_target(body, "cam");
    return std::holds_alternative<std::string>(r) ? std::get<std::string>(r) : "accepted";
  };
  EXPECT_NE(why("{").find("not JSON"), std::string::npos);
  EXPECT_NE(why("[1,2]").find("JSON object"), std::string::npos);
  EXPECT_NE(why(R"({"x":1,"y":2,"w":3})").find("'h' is missing"), std::string::npos);
  EXPECT_NE(why(R"({"x":"1","y":2,"w":3,"h":4})").find("'x' must be a number"), std::string::npos);
  // Row 16: 1e400 is past a double (500 "number overflow" before).
  EXPECT_NE(why(R"({"x":1e400,"y":2,"w":3,"h":4})").find("not JSON"), std::string::npos);
  EXPECT_NE(why(R"({"x":1e300,"y":2,"w":3,"h":4})").find("'x' is out of range"), std::string::npos);
  // Row 18: control characters and oversized labels.
  EXPECT_NE(why(R"({"x":1,"y":2,"w":3,"h":4,"label":"a\u001b[31m"})").find("'label'"),
            std::string::npos);
  EXPECT_NE(why(R"({"x":1,"y":2,"w":3,"h":4,"label":")" +
                std::string(net::kMaxLabelLength + 1, 'a') + "\"}")
                .find("'label'"),
            std::string::npos);
  EXPECT_NE(why(R"({"x":1,"y":2,"w":3,"h":4,"label":7})").find("'label' must be a string"),
            std::string::npos);
  // Bytes that are not UTF-8: refused at their key, and quoted escaped.
  const std::string not_utf8 = why("{\"x\":1,\"y\":2,\"w\":3,\"h\":4,\"label\":\"a\xff\"}");
  EXPECT_NE(not_utf8.find("not JSON at 'label'"), std::string::npos) << not_utf8;
  EXPECT_EQ(not_utf8.find('\xff'), std::string::npos) << "a raw byte quoted";
}

TEST(WebRequests, ASubscriptionIsReadAndOnePastTheLimitsIgnoredWhole) {
  const auto s = parse_subscription(R"({"subscribe": ["a", "b", 3, "a"], "all_tracks": true})");
  ASSERT_TRUE(s);
  EXPECT_EQ(s->streams, (std::set<std::string>{"a", "b"}));
  EXPECT_TRUE(s->all_tracks);
  EXPECT_FALSE(parse_subscription("not json"));
  EXPECT_FALSE(parse_subscription(R"({"subscribe": "a"})"));
  // Rows 2 and 3: a 100 000-character id, and 20 000 ids.
  EXPECT_FALSE(parse_subscription(R"({"subscribe": [")" + std::string(100000, 'x') + "\"]}"));
  std::string many = R"({"subscribe": [)";
  for (int i = 0; i < 20000; ++i)
    many += (i ? ",\"id" : "\"id") + std::to_string(i) + "\"";
  EXPECT_FALSE(parse_subscription(many + "]}"));
  const auto none = parse_subscription(R"({"subscribe": []})");
  ASSERT_TRUE(none);
  EXPECT_TRUE(none->streams.empty());
  EXPECT_FALSE(none->all_tracks);
}

// Connections per client address: counted at their first request, the
// ones past the limit refused for all their requests, and nothing kept for
// an address once its connections have closed.
TEST(WebConnectionLimit, CountsConnectionsPerAddressAndForgetsClosedOnes) {
  ConnectionLimit limit(2);
  int a1, a2, a3, b1;
  EXPECT_TRUE(limit.opened(&a1, "10.0.0.1"));
  EXPECT_TRUE(limit.opened(&a1, "10.0.0.1")) << "a second request of the same connection";
  EXPECT_TRUE(limit.opened(&a2, "10.0.0.1"));
  EXPECT_FALSE(limit.opened(&a3, "10.0.0.1"));
  EXPECT_FALSE(limit.opened(&a3, "10.0.0.1")) << "past the limit for all its requests";
  EXPECT_TRUE(limit.over(&a3));
  EXPECT_TRUE(limit.opened(&b1, "10.0.0.2")) << "another address";
  EXPECT_EQ(limit.open_from("10.0.0.1"), 3);
  limit.closed(&a3);
  limit.closed(&a1);
  EXPECT_TRUE(limit.opened(&a3, "10.0.0.1")) << "a new connection fits again";
  for (int* k : {&a2, &a3, &b1})
    limit.closed(k);
  limit.closed(&a1); // closed twice: nothing happens
  EXPECT_EQ(limit.open_from("10.0.0.1"), 0);
  EXPECT_EQ(limit.open_from("10.0.0.2"), 0);
  ConnectionLimit none(0);
  for (int i = 0; i < 1000; ++i)
    EXPECT_TRUE(none.opened(reinterpret_cast<void*>(uintptr_t(i + 1)), "10.0.0.1"));
}

} // namespace
} // namespace motiontrack::web
