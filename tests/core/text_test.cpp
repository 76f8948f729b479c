// core/text.hpp: the escaping the SVG, HTML and report writers share, and
// the length units the readers and exporters share.
#include "openmocap/core/text.hpp"

#include <gtest/gtest.h>

namespace omc {
namespace {

TEST(Text, XmlEscapeReplacesTheFiveSpecialCharacters) {
  EXPECT_EQ(xml_escape("<b a=\"x\">&'"), "&lt;b a=&quot;x&quot;&gt;&amp;&#39;");
  EXPECT_EQ(xml_escape("a &amp; b"), "a &amp;amp; b");  // already escaped text is escaped again
  EXPECT_EQ(xml_escape("plain \xc3\xa9 text"), "plain \xc3\xa9 text");  // UTF-8 passes
  EXPECT_EQ(xml_escape(""), "");
}

TEST(Text, LengthUnitsInAnyCaseAndLongForms) {
  EXPECT_EQ(parse_length_unit("mm"), 0.001);
  EXPECT_EQ(parse_length_unit("CM"), 0.01);
  EXPECT_EQ(parse_length_unit("Metres"), 1.0);
  EXPECT_EQ(parse_length_unit("in"), 0.0254);
  EXPECT_FALSE(parse_length_unit("ft"));
  EXPECT_FALSE(parse_length_unit(""));
}

}  // namespace
}  // namespace omc
