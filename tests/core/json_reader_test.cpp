// SPDX-License-Identifier: MIT
#include "core/json_reader.h"

#include "core/error.h"

#include <gtest/gtest.h>

namespace brickcast {
namespace {

std::string errorOf(const std::function<void()>& f)
{
    try {
        f();
    } catch (const Error& e) {
        return e.what();
    }
    return "";
}

TEST(JsonObject, ErrorsNameThePathAndWhatWasExpected)
{
    auto doc = nlohmann::json::parse(R"({"a": {"b": "x", "n": 3.5, "list": [1, 2]}, "extra": 1})");
    JsonObject root(doc, "f.json", "");
    JsonObject a = root.object("a");
    EXPECT_EQ(errorOf([&] { a.number("b"); }), "f.json: /a/b: expected a number, got \"x\"");
    EXPECT_EQ(errorOf([&] { a.integer("n", 0, 10); }),
              "f.json: /a/n: expected an integer in [0, 10], got 3.5");
    EXPECT_EQ(errorOf([&] { a.vector<3>("list"); }),
              "f.json: /a/list: expected an array of 3 numbers, got [1,2]");
    EXPECT_EQ(errorOf([&] { a.string("missing"); }), "f.json: /a/missing: required key is missing");
    EXPECT_EQ(errorOf([&] {
                  a.choice("b", {"p", "q"});
              }),
              "f.json: /a/b: expected one of p, q, got \"x\"");
    EXPECT_EQ(errorOf([&] { root.finish({"a"}); }),
              "f.json: /extra: unknown key (expected one of: a)");
}

TEST(JsonObject, AllowedButUnusedKeysAreReported)
{
    auto doc = nlohmann::json::parse(R"({"height": 2})");
    JsonObject o(doc, "f.json", "/camera");
    EXPECT_EQ(errorOf([&] {
                  o.finish({"fov_y", "height"});
              }),
              "f.json: /camera/height: key is not used in this context");
}

TEST(ParseJson, SyntaxErrorsGiveLineAndColumn)
{
    std::string msg = errorOf([] { parseJson("{\n  \"a\": 1,\n  \"b\" 2\n}", "s.json"); });
    EXPECT_EQ(msg.rfind("s.json:3:", 0), 0u) << msg;
    EXPECT_EQ(errorOf([] { readJsonFile("/nonexistent/x.json"); }),
              "/nonexistent/x.json: cannot open file for reading");
}

}  // namespace
}  // namespace brickcast
