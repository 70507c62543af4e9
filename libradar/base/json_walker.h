#pragma once
// Reading a JSON document with the key path of every value, so that each error names the key
// ("scene.json: key 'scene.gravity_mps2' must be a number, got string"): the scene, receiver
// constants and geometry files share it.
#include <fmt/format.h>

#include <cstdint>
#include <initializer_list>
#include <limits>
#include <nlohmann/json.hpp>
#include <string>

#include "libradar/base/errors.h"
#include "libradar/base/scene.h"

namespace radar {

class JsonWalker {
 public:
  using json = nlohmann::json;
  explicit JsonWalker(const std::string& source) : source_(source) {}

  [[noreturn]] void fail(const std::string& message) const { throw DataError(source_, message); }

  static std::string join(const std::string& prefix, const std::string& key) {
    return prefix.empty() ? key : prefix + "." + key;
  }

  json parse(const std::string& text) const {
    auto untagged = [](const std::string& what) {  // "[json.exception.parse_error.101] parse error at ..."
      const std::size_t tag_end = what.find("] ");
      return tag_end == std::string::npos ? what : what.substr(tag_end + 2);
    };
    try {
      return json::parse(text);
    } catch (const json::parse_error& e) {
      fail(fmt::format("JSON syntax error at byte {}: {}", e.byte, untagged(e.what())));
    } catch (const json::exception& e) {  // a number beyond a double's range (1e999)
      fail("JSON error: " + untagged(e.what()));
    }
  }

  // `prefix` the key path of `obj`, "" for the document itself.
  void object(const json& obj, const std::string& prefix) const {
    if (!obj.is_object())
      fail(prefix.empty() ? fmt::format("the document must be a JSON object, got {}", obj.type_name())
                          : fmt::format("key '{}' must be an object, got {}", prefix, obj.type_name()));
  }

  // A misspelt key would otherwise be silently ignored and its default used.
  void only_keys(const json& obj, const std::string& prefix, std::initializer_list<const char*> allowed) const {
    object(obj, prefix);
    for (const auto& item : obj.items()) {
      bool known = false;
      for (const char* a : allowed) known = known || item.key() == a;
      if (!known) fail(fmt::format("unknown key '{}'", join(prefix, item.key())));
    }
  }

  double number(const json& v, const std::string& path) const {
    if (!v.is_number()) fail(fmt::format("key '{}' must be a number, got {}", path, v.type_name()));
    return v.get<double>();
  }

  // null reads as NaN: "not determined" in the files that allow it.
  double number_or_null(const json& v, const std::string& path) const {
    if (v.is_null()) return std::numeric_limits<double>::quiet_NaN();
    if (!v.is_number()) fail(fmt::format("key '{}' must be a number or null, got {}", path, v.type_name()));
    return v.get<double>();
  }

  void get(const json& obj, const std::string& prefix, const char* key, double& out) const {
    if (obj.contains(key)) out = number(obj[key], join(prefix, key));
  }

  void get(const json& obj, const std::string& prefix, const char* key, std::uint64_t& out) const {
    if (!obj.contains(key)) return;
    const json& v = obj[key];
    if (!v.is_number_unsigned())
      fail(fmt::format("key '{}' must be a non-negative integer, got {}", join(prefix, key), v.dump()));
    out = v.get<std::uint64_t>();
  }

  void get(const json& obj, const std::string& prefix, const char* key, std::string& out) const {
    if (!obj.contains(key)) return;
    if (!obj[key].is_string())
      fail(fmt::format("key '{}' must be a string, got {}", join(prefix, key), obj[key].type_name()));
    out = obj[key].get<std::string>();
  }

  void get(const json& obj, const std::string& prefix, const char* key, bool& out) const {
    if (!obj.contains(key)) return;
    if (!obj[key].is_boolean())
      fail(fmt::format("key '{}' must be true or false, got {}", join(prefix, key), obj[key].dump()));
    out = obj[key].get<bool>();
  }

  const json& array(const json& v, const std::string& path, std::size_t size = 0) const {
    if (!v.is_array()) fail(fmt::format("key '{}' must be an array, got {}", path, v.type_name()));
    if (size && v.size() != size) fail(fmt::format("key '{}' must have {} elements, got {}", path, size, v.size()));
    return v;
  }

  // nulls: null elements read as NaN.
  Vec3 vec3(const json& v, const std::string& path, bool nulls = false) const {
    array(v, path, 3);
    Vec3 out;
    for (int i = 0; i < 3; ++i) {
      const std::string p = fmt::format("{}[{}]", path, i);
      out[i] = nulls ? number_or_null(v[i], p) : number(v[i], p);
    }
    return out;
  }

 private:
  std::string source_;
};

}  // namespace radar
