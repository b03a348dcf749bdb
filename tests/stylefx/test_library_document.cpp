// SPDX-License-Identifier: GPL-2.0-or-later
// The style designer's logic without a display: the library's rules, undo/redo of named edits,
// one undo step per light drag, autosave; and the same document template under Planning's plan.
#include <gtest/gtest.h>

#include <stdexcept>

#include "planning/plan/plan.h"
#include "simulation/common/error.h"
#include "stylefx/core/library_document.h"

using namespace trephine;
using namespace trephine::stylefx;

namespace {
StyleLibrary twoStyles() {
    StyleLibrary l;
    Style skin, bone;
    skin.name = "skin";
    bone.name = "bone";
    l.styles = {skin, bone};
    l.ct.ranges = {StyleRange{"skin", -500, 200, 1, 0}, StyleRange{"bone", 300, 3000, 1, 0}};
    return l;
}
std::string errorOf(const std::function<void()>& f) {
    try {
        f();
    } catch (const Error& e) {
        return e.what();
    }
    return "";
}
} // namespace

TEST(LibraryDocument, NamesStayUniqueAndRenamesFollowIntoTheTransferFunction) {
    LibraryDocument d;
    d.reset(twoStyles());
    EXPECT_FALSE(d.modified());
    EXPECT_EQ(d.addStyle(), 2);
    EXPECT_EQ(d.library().styles[2].name, "Style 1");
    EXPECT_EQ(d.library().styles[d.addStyle()].name, "Style 2");
    EXPECT_EQ(d.library().styles[d.duplicateStyle(0)].name, "skin copy");
    EXPECT_EQ(d.library().styles[d.duplicateStyle(0)].name, "skin copy 2");
    EXPECT_TRUE(d.modified());
    EXPECT_NE(errorOf([&] { d.renameStyle(0, "bone"); }).find("no other style has"), std::string::npos);
    EXPECT_NE(errorOf([&] { d.renameStyle(0, ""); }).find("no other style has"), std::string::npos);
    d.renameStyle(1, "cortical bone");
    EXPECT_EQ(d.library().ct.ranges[1].style, "cortical bone") << "the range follows the rename";
    EXPECT_NO_THROW(d.library().validate("after rename"));
    EXPECT_EQ(d.undoText(), "rename bone");
    d.undo();
    EXPECT_EQ(d.library().styles[1].name, "bone");
    EXPECT_EQ(d.library().ct.ranges[1].style, "bone");
    d.redo();
    EXPECT_EQ(d.library().ct.ranges[1].style, "cortical bone");
    EXPECT_NE(errorOf([&] { d.duplicateStyle(42); }).find("style 42"), std::string::npos);
}

TEST(LibraryDocument, AStyleInUseCannotBeDeletedAndADeleteUndoes) {
    LibraryDocument d;
    d.reset(twoStyles());
    const std::string e = errorOf([&] { d.deleteStyle(0); });
    EXPECT_NE(e.find("'skin' is used by the style transfer function"), std::string::npos) << e;
    EXPECT_EQ(d.library().styles.size(), 2u) << "nothing deleted";
    EXPECT_FALSE(d.canUndo()) << "a refused edit records nothing";
    const int extra = d.addStyle();
    d.deleteStyle(extra);
    EXPECT_EQ(d.library().styles.size(), 2u);
    d.undo();
    EXPECT_EQ(d.library().styles.size(), 3u);
}

TEST(LibraryDocument, ALightDragIsOneUndoStepAndANewPressAnother) {
    LibraryDocument d;
    d.reset(twoStyles());
    const glm::vec3 start = d.library().light;
    for (float x : {0.1f, 0.2f, 0.3f, 0.4f}) d.dragLight({x, 0.5f, 1.0f});
    d.endAmend(); // release
    EXPECT_NEAR(glm::length(d.library().light), 1.0f, 1e-6f);
    const glm::vec3 first = d.library().light;
    d.dragLight({-1.0f, 0.0f, 1.0f});
    d.endAmend();
    d.undo();
    EXPECT_NEAR(glm::distance(d.library().light, first), 0.0f, 1e-6f) << "the second drag undoes as one step";
    d.undo();
    EXPECT_NEAR(glm::distance(d.library().light, start), 0.0f, 1e-6f) << "and the first, all four moves at once";
    EXPECT_FALSE(d.canUndo());
    EXPECT_NE(errorOf([&] { d.dragLight({0, 0, 0}); }).find("non-zero"), std::string::npos);
}

TEST(UndoDocument, AutosavesEveryEditKeepsTheEditWhenSavingFailsAndNamesWhy) {
    LibraryDocument d;
    d.reset(twoStyles());
    int saves = 0;
    bool failing = false;
    d.setSaver([&](const StyleLibrary&) {
        if (failing) throw Error("library.json: disk full");
        ++saves;
    });
    d.addStyle();
    EXPECT_EQ(saves, 1);
    EXPECT_FALSE(d.modified()) << "autosaved";
    failing = true;
    d.addStyle();
    EXPECT_EQ(d.library().styles.size(), 4u) << "the edit stays";
    EXPECT_EQ(d.autosaveError(), "library.json: disk full");
    EXPECT_TRUE(d.modified());
    failing = false;
    d.undo();
    EXPECT_TRUE(d.autosaveError().empty());
    // Planning's plan is the same document: an unchanged plan records no edit.
    plan::PlanDocument p;
    plan::Plan pl;
    pl.trajectories.push_back({});
    EXPECT_TRUE(p.apply(pl, "new trajectory"));
    EXPECT_FALSE(p.apply(pl, "nothing"));
    EXPECT_EQ(p.undoText(), "new trajectory");
}
