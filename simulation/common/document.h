// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// An edited document of plain data with undo/redo, named edits, autosave and listeners: the
/// logic behind Planning's plan and the style designer's library, testable without a display
/// (the widgets map input to edits and draw). T must be copyable and equality-comparable.
#include <functional>
#include <string>
#include <utility>
#include <vector>

namespace trephine {

template <class T> class UndoDocument {
  public:
    using Listener = std::function<void(const T&)>;
    /// Writes the document (a file, atomically); throws on failure. Called after every edit.
    using Saver = std::function<void(const T&)>;

    const T& value() const { return m_value; }
    /// Replaces the value as one undoable edit named `what`; returns false (and records nothing)
    /// when it changes nothing.
    bool apply(const T& next, const std::string& what) {
        if (next == m_value) return false;
        m_undo.push_back({m_value, what});
        m_redo.clear();
        m_value = next;
        changed();
        return true;
    }
    /// Continues the newest edit when it has the same name (a drag: one undo step however many
    /// moves), else starts one.
    bool amend(const T& next, const std::string& what) {
        if (m_undo.empty() || m_undo.back().what != what || !m_amendable) {
            const bool applied = apply(next, what);
            m_amendable = applied;
            return applied;
        }
        if (next == m_value) return false;
        m_redo.clear();
        m_value = next;
        changed();
        return true;
    }
    /// Ends a run of amend() (the drag's release): the next amend starts a new edit.
    void endAmend() { m_amendable = false; }
    /// Replaces the value and clears the history (opening a file); unmodified.
    void reset(const T& v) {
        m_value = v;
        m_undo.clear();
        m_redo.clear();
        m_modified = false;
        m_amendable = false;
        for (const Listener& l : m_listeners) l(m_value);
    }
    bool canUndo() const { return !m_undo.empty(); }
    bool canRedo() const { return !m_redo.empty(); }
    std::string undoText() const { return canUndo() ? m_undo.back().what : std::string(); }
    std::string redoText() const { return canRedo() ? m_redo.back().what : std::string(); }
    void undo() { step(m_undo, m_redo); }
    void redo() { step(m_redo, m_undo); }
    /// Edited since the last reset() or markSaved().
    bool modified() const { return m_modified; }
    void markSaved() { m_modified = false; }
    /// Autosave after every edit (empty: none); a failure is kept in autosaveError(), the edit stays.
    void setSaver(Saver s) { m_saver = std::move(s); }
    const std::string& autosaveError() const { return m_autosaveError; }
    void addListener(Listener l) { m_listeners.push_back(std::move(l)); }

  protected:
    struct Step {
        T value;
        std::string what;
    };
    void step(std::vector<Step>& from, std::vector<Step>& to) {
        if (from.empty()) return;
        to.push_back({m_value, from.back().what});
        m_value = from.back().value;
        from.pop_back();
        m_amendable = false;
        changed();
    }
    void changed() {
        m_modified = true;
        if (m_saver) {
            try {
                m_saver(m_value);
                m_autosaveError.clear();
                m_modified = false;
            } catch (const std::exception& e) {
                m_autosaveError = e.what();
            }
        }
        for (const Listener& l : m_listeners) l(m_value);
    }

    T m_value{};
    std::vector<Step> m_undo, m_redo;
    bool m_modified = false, m_amendable = false;
    Saver m_saver;
    std::string m_autosaveError;
    std::vector<Listener> m_listeners;
};

} // namespace trephine
