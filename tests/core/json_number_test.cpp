// core/json_number.hpp: optional metrics as NaN in code, null in JSON and
// "n/a" in printed summaries.
#include "openmocap/core/json_number.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace omc {
namespace {

TEST(JsonNumber, OrNanReadsNumbers) {
  const Json o = Json::parse(R"({"a": 1.25, "i": 3, "u": 7, "neg": -2})");
  EXPECT_EQ(json_number_or_nan(o, "a"), 1.25);
  EXPECT_EQ(json_number_or_nan(o, "i"), 3.0);  // integers are numbers too
  EXPECT_EQ(json_number_or_nan(o, "u"), 7.0);
  EXPECT_EQ(json_number_or_nan(o, "neg"), -2.0);
  const std::string key = "a";  // a std::string key converts to string_view
  EXPECT_EQ(json_number_or_nan(o, key), 1.25);
}

TEST(JsonNumber, OrNanIsNanWhenMissingOrNotANumber) {
  const Json o = Json::parse(R"({"n": null, "s": "1.5", "b": true, "arr": [1], "obj": {"x": 1}})");
  EXPECT_TRUE(std::isnan(json_number_or_nan(o, "missing")));
  EXPECT_TRUE(std::isnan(json_number_or_nan(o, "n")));
  EXPECT_TRUE(std::isnan(json_number_or_nan(o, "s")));  // no parsing of strings
  EXPECT_TRUE(std::isnan(json_number_or_nan(o, "b")));
  EXPECT_TRUE(std::isnan(json_number_or_nan(o, "arr")));
  EXPECT_TRUE(std::isnan(json_number_or_nan(o, "obj")));
  EXPECT_TRUE(std::isnan(json_number_or_nan(o, "")));
}

TEST(JsonNumber, OrNanIsNanForNonObjects) {
  EXPECT_TRUE(std::isnan(json_number_or_nan(Json(), "a")));
  EXPECT_TRUE(std::isnan(json_number_or_nan(Json(2.0), "a")));
  EXPECT_TRUE(std::isnan(json_number_or_nan(Json::array({1, 2}), "a")));
  EXPECT_TRUE(std::isnan(json_number_or_nan(Json("a"), "a")));
  EXPECT_TRUE(std::isnan(json_number_or_nan(Json::object(), "a")));
}

TEST(JsonNumber, OrNullKeepsFiniteValues) {
  const Json a = json_number_or_null(1.5);
  ASSERT_TRUE(a.is_number_float());
  EXPECT_EQ(a.get<double>(), 1.5);
  const Json z = json_number_or_null(0.0);
  ASSERT_TRUE(z.is_number());
  EXPECT_EQ(z.get<double>(), 0.0);
  const Json neg = json_number_or_null(-3.0);
  ASSERT_TRUE(neg.is_number());
  EXPECT_EQ(neg.get<double>(), -3.0);
  EXPECT_EQ(json_number_or_null(2.25).dump(), "2.25");
}

TEST(JsonNumber, OrNullIsNullForNanAndInfinity) {
  EXPECT_TRUE(json_number_or_null(std::numeric_limits<double>::quiet_NaN()).is_null());
  EXPECT_TRUE(json_number_or_null(std::numeric_limits<double>::infinity()).is_null());
  EXPECT_TRUE(json_number_or_null(-std::numeric_limits<double>::infinity()).is_null());
  EXPECT_EQ(json_number_or_null(std::nan("")).dump(), "null");
}

TEST(JsonNumber, FormatUsesTwoDecimalsByDefault) {
  EXPECT_EQ(format_json_number(Json(1.234)), "1.23");
  EXPECT_EQ(format_json_number(Json(2.5)), "2.50");
  EXPECT_EQ(format_json_number(Json(3)), "3.00");  // an integer is formatted as a double
  EXPECT_EQ(format_json_number(Json(-0.125)), "-0.12");
}

TEST(JsonNumber, FormatIsNaForNonNumbers) {
  EXPECT_EQ(format_json_number(Json()), "n/a");
  EXPECT_EQ(format_json_number(Json("1.5")), "n/a");
  EXPECT_EQ(format_json_number(Json(true)), "n/a");
  EXPECT_EQ(format_json_number(Json::object()), "n/a");
  EXPECT_EQ(format_json_number(Json::array({1})), "n/a");
  EXPECT_EQ(format_json_number(Json(), "{:.4f}"), "n/a");
  // A missing key read with value(): null, so n/a.
  const Json o = Json::parse(R"({"a": 1})");
  EXPECT_EQ(format_json_number(o.value("b", Json())), "n/a");
  EXPECT_EQ(format_json_number(o.value("a", Json())), "1.00");
}

TEST(JsonNumber, FormatTakesACustomFormat) {
  EXPECT_EQ(format_json_number(Json(1.23456), "{:.4f}"), "1.2346");
  EXPECT_EQ(format_json_number(Json(7), "{:.1f}"), "7.0");
  EXPECT_EQ(format_json_number(Json(2.5), "{:>6.1f}"), "   2.5");
  EXPECT_EQ(format_json_number(Json(0.5), "{:.0f} %"), "0 %");
  EXPECT_EQ(format_json_number(Json(1234.5), "{:.5g}"), "1234.5");
}

}  // namespace
}  // namespace omc
