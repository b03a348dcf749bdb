// SPDX-License-Identifier: GPL-2.0-or-later
#include "planning/case/plist.h"

#include <charconv>
#include <cstdlib>
#include <cstring>

#include <pugixml.hpp>

#include "simulation/image/image.h"

namespace trephine::plist {

const Value* Value::find(std::string_view key) const {
    if (const Dict* d = std::get_if<Dict>(&v))
        for (const auto& [k, val] : *d)
            if (k == key) return &val;
    return nullptr;
}

std::optional<double> Value::number() const {
    if (const double* d = std::get_if<double>(&v)) return *d;
    if (const long long* i = std::get_if<long long>(&v)) return double(*i);
    return std::nullopt;
}

namespace {

Value parseNode(const pugi::xml_node& n, const std::string& what, int depth) {
    if (depth > 64) throw Error(what + ": plist nests deeper than 64 levels");
    const char* name = n.name();
    Value out;
    if (!std::strcmp(name, "dict")) {
        Dict d;
        std::string key;
        bool haveKey = false;
        for (pugi::xml_node c = n.first_child(); c; c = c.next_sibling()) {
            if (c.type() != pugi::node_element) continue;
            if (!std::strcmp(c.name(), "key")) {
                if (haveKey) throw Error(what + ": plist dict has key '" + key + "' without a value");
                key = c.text().as_string();
                haveKey = true;
            } else {
                if (!haveKey) throw Error(what + ": plist dict has a value without a key");
                d.push_back(DictEntry{key, parseNode(c, what, depth + 1)});
                haveKey = false;
            }
        }
        if (haveKey) throw Error(what + ": plist dict ends after key '" + key + "'");
        out.v = std::move(d);
    } else if (!std::strcmp(name, "array")) {
        Array a;
        for (pugi::xml_node c = n.first_child(); c; c = c.next_sibling())
            if (c.type() == pugi::node_element) a.push_back(parseNode(c, what, depth + 1));
        out.v = std::move(a);
    } else if (!std::strcmp(name, "string") || !std::strcmp(name, "date") || !std::strcmp(name, "data")) {
        out.v = std::string(n.text().as_string());
    } else if (!std::strcmp(name, "integer")) {
        const char* t = n.text().as_string();
        long long x = 0;
        auto [p, ec] = std::from_chars(t, t + std::strlen(t), x);
        if (ec != std::errc() || *p) throw Error(what + ": plist integer '" + std::string(t) + "' is not an integer");
        out.v = x;
    } else if (!std::strcmp(name, "real")) {
        const char* t = n.text().as_string();
        char* end = nullptr;
        double x = std::strtod(t, &end);
        if (end == t || *end) throw Error(what + ": plist real '" + std::string(t) + "' is not a number");
        out.v = x;
    } else if (!std::strcmp(name, "true")) {
        out.v = true;
    } else if (!std::strcmp(name, "false")) {
        out.v = false;
    } else {
        throw Error(what + ": unknown plist element <" + std::string(name) + ">");
    }
    return out;
}

} // namespace

Value parse(std::string_view xml, const std::string& what) {
    pugi::xml_document doc;
    pugi::xml_parse_result r = doc.load_buffer(xml.data(), xml.size(), pugi::parse_default, pugi::encoding_utf8);
    if (!r) throw Error(what + ": not a valid XML plist (" + r.description() + " at byte " + std::to_string(r.offset) + ")");
    pugi::xml_node root = doc.child("plist");
    if (!root) throw Error(what + ": XML has no <plist> root element");
    for (pugi::xml_node c = root.first_child(); c; c = c.next_sibling())
        if (c.type() == pugi::node_element) return parseNode(c, what, 0);
    throw Error(what + ": <plist> is empty");
}

} // namespace trephine::plist
