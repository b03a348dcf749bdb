// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// The style library as the designer edits it: undo/redo of named edits, the library's rules
/// (unique non-empty names, a style in use by a transfer function cannot be deleted, a rename
/// follows into the transfer functions), one undo step per light drag, autosave through a saver
/// the desktop layer gives (stylefx/io writes the file). No display: the designer widget maps
/// input to these calls and draws; the tests call them directly.
#include <string>

#include <glm/glm.hpp>

#include "simulation/common/document.h"
#include "stylefx/core/style.h"

namespace trephine::stylefx {

class LibraryDocument : public UndoDocument<StyleLibrary> {
  public:
    const StyleLibrary& library() const { return value(); }
    /// A new style named "Style N" (the first N free); returns its index.
    int addStyle();
    /// A copy of style `i` named "NAME copy" (then "NAME copy 2", …); returns its index.
    int duplicateStyle(int i);
    /// Throws Error naming the style when a transfer-function range uses it (change that first),
    /// or when `i` is out of range.
    void deleteStyle(int i);
    /// Throws Error when the name is empty or another style has it; the transfer functions'
    /// ranges follow the rename.
    void renameStyle(int i, const std::string& name);
    /// Replaces style `i` (an editor's change) as the edit `what`.
    void setStyle(int i, const Style& s, const std::string& what);
    /// The shared light (eye space, toward the light): a drag's moves amend one edit until
    /// endAmend() (the release).
    void dragLight(const glm::vec3& towardLight);

  private:
    void check(int i) const;
};

} // namespace trephine::stylefx
