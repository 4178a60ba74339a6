// A minimal streaming JSON writer for the command-line tools' machine-readable output.
#pragma once

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

namespace common {

class JsonWriter {
 public:
  JsonWriter& BeginObject() { Sep(); out_ += '{'; first_.push_back(true); return *this; }
  JsonWriter& EndObject() { out_ += '}'; first_.pop_back(); return *this; }
  JsonWriter& BeginArray() { Sep(); out_ += '['; first_.push_back(true); return *this; }
  JsonWriter& EndArray() { out_ += ']'; first_.pop_back(); return *this; }
  JsonWriter& Key(const std::string& k) {
    Sep();
    String(k);
    out_ += ':';
    after_key_ = true;
    return *this;
  }
  JsonWriter& Value(double v) {
    Sep();
    if (!std::isfinite(v)) {
      out_ += "null";
    } else {
      char buf[32];
      std::snprintf(buf, sizeof buf, "%.17g", v);
      out_ += buf;
    }
    return *this;
  }
  JsonWriter& Value(long long v) { Sep(); out_ += std::to_string(v); return *this; }
  JsonWriter& Value(int v) { return Value(static_cast<long long>(v)); }
  JsonWriter& Value(unsigned long long v) { Sep(); out_ += std::to_string(v); return *this; }
  JsonWriter& Value(unsigned v) { return Value(static_cast<unsigned long long>(v)); }
  JsonWriter& Value(unsigned long v) { return Value(static_cast<unsigned long long>(v)); }
  JsonWriter& Value(long v) { return Value(static_cast<long long>(v)); }
  JsonWriter& Value(bool v) { Sep(); out_ += v ? "true" : "false"; return *this; }
  JsonWriter& Value(const std::string& s) { Sep(); String(s); return *this; }
  JsonWriter& Value(const char* s) { return Value(std::string(s)); }
  // Inserts already-serialised JSON as the value of `k`.
  JsonWriter& RawField(const std::string& k, const std::string& json) {
    Key(k);
    Sep();
    out_ += json.empty() ? "null" : json;
    return *this;
  }
  template <class V>
  JsonWriter& Field(const std::string& k, const V& v) { Key(k); return Value(v); }
  template <class It>
  JsonWriter& Array(It begin, It end) {
    BeginArray();
    for (It it = begin; it != end; ++it) Value(*it);
    return EndArray();
  }
  template <class C>
  JsonWriter& ArrayField(const std::string& k, const C& c) { Key(k); return Array(std::begin(c), std::end(c)); }
  const std::string& str() const { return out_; }

 private:
  void Sep() {
    if (after_key_) { after_key_ = false; return; }
    if (!first_.empty()) {
      if (!first_.back()) out_ += ',';
      first_.back() = false;
    }
  }
  void String(const std::string& s) {
    out_ += '"';
    for (char c : s) {
      switch (c) {
        case '"': out_ += "\\\""; break;
        case '\\': out_ += "\\\\"; break;
        case '\n': out_ += "\\n"; break;
        case '\t': out_ += "\\t"; break;
        default:
          if (static_cast<unsigned char>(c) < 0x20) {
            char buf[8];
            std::snprintf(buf, sizeof buf, "\\u%04x", c);
            out_ += buf;
          } else {
            out_ += c;
          }
      }
    }
    out_ += '"';
  }
  std::string out_;
  std::vector<bool> first_;
  bool after_key_ = false;
};

}  // namespace common
