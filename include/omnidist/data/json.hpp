#pragma once
// A small JSON value with a strict recursive-descent parser and a writer.
// Enough for COCO annotation files; errors name the file and line.
// (No JSON library is installed on the build machine; nlohmann-json3-dev is
// available from apt and could replace this if the project adds it.)
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

namespace omnidist::data {

class Json {
 public:
  enum class Type { Null, Bool, Number, String, Array, Object };
  using Array = std::vector<Json>;
  using Object = std::map<std::string, Json>;

  Json() = default;
  Json(std::nullptr_t) {}
  Json(bool b) : type_(Type::Bool), num_(b ? 1 : 0) {}
  Json(double v) : type_(Type::Number), num_(v) {}
  Json(int v) : type_(Type::Number), num_(v) {}
  Json(int64_t v) : type_(Type::Number), num_(double(v)) {}
  Json(unsigned v) : type_(Type::Number), num_(v) {}
  Json(uint64_t v) : type_(Type::Number), num_(double(v)) {}
  Json(const char* s) : type_(Type::String), str_(s) {}
  Json(std::string s) : type_(Type::String), str_(std::move(s)) {}
  Json(Array a);
  Json(Object o);

  /// Parse `text`; InputError(file, line, ...) on malformed input.
  static Json parse(const std::string& text, const std::string& file = "<json>");
  /// Compact text (no spaces), keys in sorted order.
  std::string dump() const;

  Type type() const { return type_; }
  bool is_null() const { return type_ == Type::Null; }
  bool is_bool() const { return type_ == Type::Bool; }
  bool is_number() const { return type_ == Type::Number; }
  bool is_string() const { return type_ == Type::String; }
  bool is_array() const { return type_ == Type::Array; }
  bool is_object() const { return type_ == Type::Object; }

  // Accessors throw omnidist::Error on a type mismatch.
  bool as_bool() const;
  double as_number() const;
  const std::string& as_string() const;
  const Array& as_array() const;
  const Object& as_object() const;
  Array& as_array();
  Object& as_object();

  /// Object member or nullptr when absent (or when this is not an object).
  const Json* find(const std::string& key) const;
  /// Object member; Error naming the key when absent.
  const Json& at(const std::string& key) const;
  /// Object member, created (as null) when absent; a null becomes an object.
  Json& operator[](const std::string& key);
  size_t size() const;  ///< elements of an array or members of an object, else 0

 private:
  Type type_ = Type::Null;
  double num_ = 0;
  std::string str_;
  // shared_ptr keeps Json copyable with incomplete recursive types.
  std::shared_ptr<Array> arr_;
  std::shared_ptr<Object> obj_;
};

}  // namespace omnidist::data
