// SPDX-License-Identifier: GPL-2.0-or-later
#include "app/report_view.h"

#include <filesystem>

#include <QComboBox>
#include <QDesktopServices>
#include <QDialogButtonBox>
#include <QFile>
#include <QHBoxLayout>
#include <QImage>
#include <QLabel>
#include <QPainter>
#include <QPushButton>
#include <QSvgRenderer>
#include <QUrl>
#include <QVBoxLayout>

#include "app/training/history.h"
#include "app/training/report_html.h"
#include "planning/case/patient_case.h"

namespace trephine::app {
using namespace trephine::training;

ReportView::ReportView(QWidget* parent) : QTextBrowser(parent) {
    setOpenLinks(false);
    setReadOnly(true);
}

bool ReportView::openFile(const QString& path) {
    QFile f(path);
    if (!f.open(QIODevice::ReadOnly)) {
        setPlainText(QString("The report %1 cannot be read: %2").arg(path, f.errorString()));
        return false;
    }
    m_path = path;
    showHtml(QString::fromUtf8(f.readAll()));
    return true;
}

void ReportView::showHtml(const QString& html) {
    m_decoded = 0;
    setHtml(html);
}

QVariant ReportView::loadResource(int type, const QUrl& name) {
    // data:image/svg+xml;base64,… and data:image/png;base64,… — the page's pictures.
    const QByteArray url = name.toEncoded();
    if (type == QTextDocument::ImageResource && url.startsWith("data:")) {
        const int comma = url.indexOf(',');
        if (comma < 0) return {};
        const QByteArray head = url.mid(5, comma - 5), data = QByteArray::fromBase64(QByteArray::fromPercentEncoding(url.mid(comma + 1)));
        if (head.startsWith("image/svg+xml")) {
            QSvgRenderer r(data);
            if (!r.isValid()) return {};
            const qreal dpr = devicePixelRatioF();
            QImage img(r.defaultSize() * dpr, QImage::Format_ARGB32_Premultiplied);
            img.setDevicePixelRatio(dpr);
            img.fill(Qt::white);
            QPainter p(&img);
            r.render(&p, QRectF(QPointF(0, 0), QSizeF(r.defaultSize())));
            p.end();
            ++m_decoded;
            return img;
        }
        QImage img;
        if (img.loadFromData(data)) {
            ++m_decoded;
            return img;
        }
        return {};
    }
    return QTextBrowser::loadResource(type, name);
}

ReportDialog::ReportDialog(const QString& htmlPath, QWidget* parent) : QDialog(parent) {
    setObjectName("reportDialog");
    setWindowTitle("Session report");
    resize(980, 860);
    auto* lay = new QVBoxLayout(this);
    m_view = new ReportView(this);
    m_view->setObjectName("reportView");
    m_view->openFile(htmlPath);
    lay->addWidget(m_view, 1);
    auto* buttons = new QDialogButtonBox(QDialogButtonBox::Close, this);
    QPushButton* browser = buttons->addButton("Open in the web browser", QDialogButtonBox::ActionRole);
    connect(browser, &QPushButton::clicked, this, [htmlPath] { QDesktopServices::openUrl(QUrl::fromLocalFile(htmlPath)); });
    connect(buttons, &QDialogButtonBox::rejected, this, &QDialog::reject);
    auto* where = new QLabel(QString("Saved as %1").arg(htmlPath), this);
    where->setTextInteractionFlags(Qt::TextSelectableByMouse);
    lay->addWidget(where);
    lay->addWidget(buttons);
}

HistoryDialog::HistoryDialog(const std::string& caseDir, QWidget* parent) : QDialog(parent), m_caseDir(caseDir) {
    setObjectName("historyDialog");
    setWindowTitle("Training history");
    resize(1000, 860);
    auto* lay = new QVBoxLayout(this);
    auto* row = new QHBoxLayout;
    m_a = new QComboBox(this);
    m_a->setObjectName("historyFirst");
    m_b = new QComboBox(this);
    m_b->setObjectName("historySecond");
    row->addWidget(new QLabel("Session", this));
    row->addWidget(m_a, 1);
    row->addWidget(new QLabel("and", this));
    row->addWidget(m_b, 1);
    auto* cmp = new QPushButton("Compare", this);
    cmp->setObjectName("historyCompare");
    auto* all = new QPushButton("History", this);
    auto* open = new QPushButton("Open report", this);
    auto* ref = new QPushButton("Make the first the reference", this);
    ref->setObjectName("historyMarkReference");
    row->addWidget(cmp);
    row->addWidget(all);
    row->addWidget(open);
    row->addWidget(ref);
    lay->addLayout(row);
    m_view = new ReportView(this);
    m_view->setObjectName("historyView");
    lay->addWidget(m_view, 1);
    m_status = new QLabel(this);
    lay->addWidget(m_status);
    connect(cmp, &QPushButton::clicked, this, [this] { compare(); });
    connect(all, &QPushButton::clicked, this, [this] { showHistory(); });
    connect(open, &QPushButton::clicked, this, [this] { openFirstReport(); });
    connect(ref, &QPushButton::clicked, this, [this] { markFirstAsReference(); });
    fill();
    showHistory();
}

void HistoryDialog::fill() {
    m_a->clear();
    m_b->clear();
    for (const HistoryEntry& e : listHistory(m_caseDir)) {
        const QString text = QString("%1 (%2)").arg(QString::fromStdString(e.started.empty() ? e.id : e.started), QString::fromStdString(e.stateText()));
        m_a->addItem(text, QString::fromStdString(e.id));
        m_b->addItem(text, QString::fromStdString(e.id));
    }
    // The two newest complete sessions, oldest first.
    int last = -1, before = -1;
    const auto h = listHistory(m_caseDir);
    for (int i = 0; i < int(h.size()); ++i)
        if (h[std::size_t(i)].state == HistoryEntry::State::Complete) before = last, last = i;
    if (before >= 0) m_a->setCurrentIndex(before);
    if (last >= 0) m_b->setCurrentIndex(last);
}

void HistoryDialog::showHistory() {
    std::optional<Reference> ref;
    QString note;
    try {
        ref = readReference(m_caseDir);
    } catch (const std::exception& e) {
        note = QString("The reference cannot be read: %1").arg(e.what());
    }
    std::string name = m_caseDir;
    try {
        name = PatientCase::open(m_caseDir).name();
    } catch (const std::exception&) {
    }
    const auto h = listHistory(m_caseDir);
    m_view->showHtml(QString::fromStdString(historyHtml(name, h, ref ? &*ref : nullptr)));
    m_status->setText(note.isEmpty() ? QString("%1 session(s)").arg(h.size()) : note);
}

bool HistoryDialog::compare() {
    try {
        const HistoryEntry a = findSession(m_caseDir, m_a->currentData().toString().toStdString());
        const HistoryEntry b = findSession(m_caseDir, m_b->currentData().toString().toStdString());
        std::optional<Reference> ref;
        try {
            ref = readReference(m_caseDir);
        } catch (const std::exception&) {
        }
        m_view->showHtml(QString::fromStdString(compareHtml(PatientCase::open(m_caseDir).name(), a, b, ref ? &*ref : nullptr)));
        const bool ok = a.metrics && b.metrics;
        m_status->setText(ok ? "Two sessions side by side" : "One of the two cannot be compared (see above)");
        return ok;
    } catch (const std::exception& e) {
        m_status->setText(QString("Compare: %1").arg(e.what()));
        return false;
    }
}

bool HistoryDialog::markFirstAsReference() {
    try {
        const HistoryEntry a = findSession(m_caseDir, m_a->currentData().toString().toStdString());
        markReference(m_caseDir, a, "session " + a.started);
        showHistory();
        m_status->setText(QString("Session %1 is now the case's reference").arg(QString::fromStdString(a.id)));
        return true;
    } catch (const std::exception& e) {
        m_status->setText(QString("Reference: %1").arg(e.what()));
        return false;
    }
}

bool HistoryDialog::openFirstReport() {
    try {
        const HistoryEntry a = findSession(m_caseDir, m_a->currentData().toString().toStdString());
        const std::string html = (std::filesystem::path(a.folder) / "report.html").string();
        if (a.state != HistoryEntry::State::Complete || !std::filesystem::exists(html))
            throw std::runtime_error("session " + a.id + " has no report (" + a.stateText() + ")");
        auto* d = new ReportDialog(QString::fromStdString(html), this);
        d->setAttribute(Qt::WA_DeleteOnClose);
        d->show();
        return true;
    } catch (const std::exception& e) {
        m_status->setText(QString("Open report: %1").arg(e.what()));
        return false;
    }
}

} // namespace trephine::app
