// SPDX-License-Identifier: GPL-2.0-or-later
#include "stylefx/core/library_document.h"

#include <cmath>

#include "simulation/common/error.h"

namespace trephine::stylefx {

void LibraryDocument::check(int i) const {
    if (i < 0 || i >= int(library().styles.size()))
        throw Error("style " + std::to_string(i) + ": the library has " + std::to_string(library().styles.size()) + " styles");
}

int LibraryDocument::addStyle() {
    StyleLibrary n = library();
    Style s;
    int k = 1;
    while (n.indexOf("Style " + std::to_string(k)) >= 0) ++k;
    s.name = "Style " + std::to_string(k);
    n.styles.push_back(s);
    apply(n, "add " + s.name);
    return int(n.styles.size()) - 1;
}

int LibraryDocument::duplicateStyle(int i) {
    check(i);
    StyleLibrary n = library();
    Style s = n.styles[std::size_t(i)];
    const std::string base = s.name + " copy";
    s.name = base;
    for (int k = 2; n.indexOf(s.name) >= 0; ++k) s.name = base + " " + std::to_string(k);
    n.styles.push_back(s);
    apply(n, "duplicate " + n.styles[std::size_t(i)].name);
    return int(n.styles.size()) - 1;
}

void LibraryDocument::deleteStyle(int i) {
    check(i);
    StyleLibrary n = library();
    const std::string name = n.styles[std::size_t(i)].name;
    for (const StyleTransfer* t : {&n.ct, &n.mri})
        for (const StyleRange& r : t->ranges)
            if (r.style == name) throw Error("'" + name + "' is used by the style transfer function; change that range first");
    n.styles.erase(n.styles.begin() + i);
    apply(n, "delete " + name);
}

void LibraryDocument::renameStyle(int i, const std::string& name) {
    check(i);
    const std::string old = library().styles[std::size_t(i)].name;
    if (name == old) return;
    if (name.empty() || library().indexOf(name) >= 0) throw Error("a style needs a name no other style has ('" + name + "')");
    StyleLibrary n = library();
    n.styles[std::size_t(i)].name = name;
    for (StyleTransfer* t : {&n.ct, &n.mri})
        for (StyleRange& r : t->ranges)
            if (r.style == old) r.style = name;
    apply(n, "rename " + old);
}

void LibraryDocument::setStyle(int i, const Style& s, const std::string& what) {
    check(i);
    if (s.name != library().styles[std::size_t(i)].name) throw Error("setStyle: rename a style with renameStyle ('" + s.name + "')");
    StyleLibrary n = library();
    n.styles[std::size_t(i)] = s;
    apply(n, what);
}

void LibraryDocument::dragLight(const glm::vec3& towardLight) {
    const float len = glm::length(towardLight);
    if (!(len > 0.0f) || !std::isfinite(len)) throw Error("the light's direction must be a finite, non-zero vector");
    StyleLibrary n = library();
    n.light = towardLight / len;
    amend(n, "move the light");
}

} // namespace trephine::stylefx
