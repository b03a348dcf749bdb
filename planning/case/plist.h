// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// Apple XML property lists (the metadata layer of InVesalius `.inv3` projects), parsed with
/// pugixml into a small value tree.

#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <variant>
#include <vector>

namespace trephine::plist {

struct Value;
struct DictEntry;
using Array = std::vector<Value>;
using Dict = std::vector<DictEntry>; ///< keeps file order (a vector of a struct: complete where it is used)

struct Value {
    std::variant<std::monostate, std::string, double, long long, bool, Array, Dict> v;

    bool isDict() const { return std::holds_alternative<Dict>(v); }
    bool isArray() const { return std::holds_alternative<Array>(v); }
    bool isString() const { return std::holds_alternative<std::string>(v); }
    bool isNumber() const { return std::holds_alternative<double>(v) || std::holds_alternative<long long>(v); }
    /// Member of a dict, or nullptr when absent or when this is no dict.
    const Value* find(std::string_view key) const;
    /// Number as double; nullopt for anything else.
    std::optional<double> number() const;
    const std::string* string() const { return std::get_if<std::string>(&v); }
    const Array* array() const { return std::get_if<Array>(&v); }
};

struct DictEntry {
    std::string key;
    Value value;
};

/// Parses a plist document. Throws trephine::Error naming `what` (usually the file) on
/// malformed XML or an unknown element.
Value parse(std::string_view xml, const std::string& what);

} // namespace trephine::plist
