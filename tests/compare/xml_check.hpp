#pragma once
// A strict little XML reader for the tests (no dependency): elements,
// attributes in single or double quotes, text, comments, the XML
// declaration, the five named entities and numeric character references.
// Throws std::runtime_error at the first thing that is not well-formed.
#include <cctype>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace omc::test {

struct XmlElement {
  std::string name;
  std::vector<std::pair<std::string, std::string>> attributes;  ///< unescaped values
  std::vector<std::unique_ptr<XmlElement>> children;
  std::string text;  ///< the element's own text, unescaped
  const std::string* attribute(const std::string& key) const {
    for (const auto& [k, v] : attributes)
      if (k == key) return &v;
    return nullptr;
  }
  /// Every descendant (depth first) named `n`.
  void find_all(const std::string& n, std::vector<const XmlElement*>& out) const {
    for (const auto& c : children) {
      if (c->name == n) out.push_back(c.get());
      c->find_all(n, out);
    }
  }
};

class XmlReader {
 public:
  explicit XmlReader(const std::string& s) : s_(s) {}
  std::unique_ptr<XmlElement> parse() {
    skip_ws();
    if (starts("<?xml")) {
      const auto e = s_.find("?>", i_);
      if (e == std::string::npos) fail("unterminated XML declaration");
      i_ = e + 2;
    }
    skip_misc();
    if (!starts("<")) fail("no root element");
    auto root = element();
    skip_misc();
    if (i_ != s_.size()) fail("content after the root element");
    return root;
  }

 private:
  [[noreturn]] void fail(const std::string& what) const {
    throw std::runtime_error("XML: " + what + " at offset " + std::to_string(i_));
  }
  bool starts(const char* p) const { return s_.compare(i_, std::char_traits<char>::length(p), p) == 0; }
  void skip_ws() {
    while (i_ < s_.size() && std::isspace(static_cast<unsigned char>(s_[i_]))) ++i_;
  }
  void skip_misc() {
    for (;;) {
      skip_ws();
      if (!starts("<!--")) return;
      comment();
    }
  }
  void comment() {
    const auto e = s_.find("-->", i_ + 4);
    if (e == std::string::npos) fail("unterminated comment");
    i_ = e + 3;
  }
  static bool name_char(char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_' || c == ':' || c == '.';
  }
  std::string name() {
    const size_t b = i_;
    if (i_ >= s_.size() || !(std::isalpha(static_cast<unsigned char>(s_[i_])) || s_[i_] == '_')) fail("bad name");
    while (i_ < s_.size() && name_char(s_[i_])) ++i_;
    return s_.substr(b, i_ - b);
  }
  std::string unescape(const std::string& t) const {
    std::string o;
    for (size_t k = 0; k < t.size(); ++k) {
      if (t[k] == '<') fail("'<' in text or attribute");
      if (t[k] != '&') {
        o += t[k];
        continue;
      }
      const auto semi = t.find(';', k);
      if (semi == std::string::npos) fail("unterminated entity");
      const std::string ent = t.substr(k + 1, semi - k - 1);
      if (ent == "amp") o += '&';
      else if (ent == "lt") o += '<';
      else if (ent == "gt") o += '>';
      else if (ent == "quot") o += '"';
      else if (ent == "apos") o += '\'';
      else if (ent.size() > 1 && ent[0] == '#') o += '?';
      else fail("unknown entity &" + ent + ";");
      k = semi;
    }
    return o;
  }
  std::unique_ptr<XmlElement> element() {
    ++i_;  // '<'
    auto e = std::make_unique<XmlElement>();
    e->name = name();
    for (;;) {
      skip_ws();
      if (i_ >= s_.size()) fail("unterminated start tag");
      if (starts("/>")) {
        i_ += 2;
        return e;
      }
      if (s_[i_] == '>') {
        ++i_;
        break;
      }
      const std::string key = name();
      for (const auto& [k, v] : e->attributes)
        if (k == key) fail("attribute " + key + " given twice");
      skip_ws();
      if (i_ >= s_.size() || s_[i_] != '=') fail("attribute without '='");
      ++i_;
      skip_ws();
      if (i_ >= s_.size() || (s_[i_] != '"' && s_[i_] != '\'')) fail("unquoted attribute value");
      const char q = s_[i_++];
      const auto end = s_.find(q, i_);
      if (end == std::string::npos) fail("unterminated attribute value");
      e->attributes.emplace_back(key, unescape(s_.substr(i_, end - i_)));
      i_ = end + 1;
    }
    for (;;) {
      const auto lt = s_.find('<', i_);
      if (lt == std::string::npos) fail("unterminated element " + e->name);
      e->text += unescape(s_.substr(i_, lt - i_));
      i_ = lt;
      if (starts("<!--")) {
        comment();
      } else if (starts("</")) {
        i_ += 2;
        if (name() != e->name) fail("end tag does not match " + e->name);
        skip_ws();
        if (i_ >= s_.size() || s_[i_] != '>') fail("bad end tag");
        ++i_;
        return e;
      } else {
        e->children.push_back(element());
      }
    }
  }
  const std::string& s_;
  size_t i_ = 0;
};

}  // namespace omc::test
