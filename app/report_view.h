// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// The training report in the app: the same self-contained HTML file a browser opens (its SVG
/// pictures and PNG snapshots inlined as data: URIs, which this view decodes and draws with
/// QSvgRenderer), the history with the trend of each metric, two sessions compared, and a
/// session marked as the case's reference.
#include <QDialog>
#include <QTextBrowser>

#include <optional>
#include <vector>

#include "app/training/history.h"

class QComboBox;
class QLabel;
class QPushButton;

namespace trephine::app {

class ReportView : public QTextBrowser {
    Q_OBJECT
  public:
    explicit ReportView(QWidget* parent = nullptr);
    /// Shows an HTML file; false (the reason in the view) when it cannot be read.
    bool openFile(const QString& path);
    void showHtml(const QString& html);
    QString path() const { return m_path; }
    /// Data-URI images decoded so far (what the page's pictures became).
    int imagesDecoded() const { return m_decoded; }

  protected:
    QVariant loadResource(int type, const QUrl& name) override;

  private:
    QString m_path;
    int m_decoded = 0;
};

/// A session's report (Simulation ▸ Reports, and at the end of a session).
class ReportDialog : public QDialog {
    Q_OBJECT
  public:
    ReportDialog(const QString& htmlPath, QWidget* parent = nullptr);
    ReportView* view() const { return m_view; }

  private:
    ReportView* m_view = nullptr;
};

/// Simulation ▸ History: the case's sessions and trends; pick two to compare, one to open or to
/// make the case's reference.
class HistoryDialog : public QDialog {
    Q_OBJECT
  public:
    HistoryDialog(const std::string& caseDir, QWidget* parent = nullptr);
    ReportView* view() const { return m_view; }
    QComboBox* first() const { return m_a; }
    QComboBox* second() const { return m_b; }
    /// Rebuilds the page (the history or the comparison of the two chosen).
    void showHistory();
    bool compare();               ///< the two chosen, side by side; false when one is not complete
    bool markFirstAsReference();  ///< the first chosen becomes the reference
    bool openFirstReport();       ///< its report in a ReportDialog

  private:
    void reload();
    void fill();
    const training::HistoryEntry* chosen(const QComboBox* box) const;
    std::string m_caseDir, m_caseName;
    std::vector<training::HistoryEntry> m_history; ///< in the combo boxes' order
    std::optional<training::Reference> m_reference;
    QString m_referenceNote; ///< why the reference cannot be read ("" when fine or none)
    ReportView* m_view = nullptr;
    QComboBox *m_a = nullptr, *m_b = nullptr;
    QLabel* m_status = nullptr;
};

} // namespace trephine::app
