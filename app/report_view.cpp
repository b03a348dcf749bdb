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
    reload();
    fill();
    showHistory();
}

void HistoryDialog::reload() {
    // The case's history, reference and name, read once (each session's metrics.json is read by
    // listHistory); the buttons below work on this.
    m_history = listHistory(m_caseDir);
    m_reference.reset();
    m_referenceNote.clear();
    try {
        m_reference = readReference(m_caseDir);
    } catch (const std::exception& e) {
        m_referenceNote = QString("The reference cannot be read: %1").arg(e.what());
    }
    m_caseName = m_caseDir;
    try {
        m_caseName = PatientCase::open(m_caseDir).name();
    } catch (const std::exception&) {
    }
}

void HistoryDialog::fill() {
    m_a->clear();
    m_b->clear();
    int last = -1, before = -1;
    for (int i = 0; i < int(m_history.size()); ++i) {
        const HistoryEntry& e = m_history[std::size_t(i)];
        const QString text = QString("%1 (%2)").arg(QString::fromStdString(e.started.empty() ? e.id : e.started), QString::fromStdString(e.stateText()));
        m_a->addItem(text, QString::fromStdString(e.id));
        m_b->addItem(text, QString::fromStdString(e.id));
        if (e.state == HistoryEntry::State::Complete) before = last, last = i;
    }
    // The two newest complete sessions, oldest first.
    if (before >= 0) m_a->setCurrentIndex(before);
    if (last >= 0) m_b->setCurrentIndex(last);
}

const HistoryEntry* HistoryDialog::chosen(const QComboBox* box) const {
    const int i = box->currentIndex();
    return i >= 0 && i < int(m_history.size()) ? &m_history[std::size_t(i)] : nullptr;
}

void HistoryDialog::showHistory() {
    m_view->showHtml(QString::fromStdString(historyHtml(m_caseName, m_history, m_reference ? &*m_reference : nullptr)));
    m_status->setText(m_referenceNote.isEmpty() ? QString("%1 session(s)").arg(m_history.size()) : m_referenceNote);
}

bool HistoryDialog::compare() {
    const HistoryEntry *a = chosen(m_a), *b = chosen(m_b);
    if (!a || !b) {
        m_status->setText("Compare: the case has no sessions yet");
        return false;
    }
    m_view->showHtml(QString::fromStdString(compareHtml(m_caseName, *a, *b, m_reference ? &*m_reference : nullptr)));
    const bool ok = a->metrics && b->metrics;
    m_status->setText(ok ? "Two sessions side by side" : "One of the two cannot be compared (see above)");
    return ok;
}

bool HistoryDialog::markFirstAsReference() {
    const HistoryEntry* a = chosen(m_a);
    try {
        if (!a) throw std::runtime_error("the case has no sessions yet");
        const std::string id = a->id;
        markReference(m_caseDir, *a, "session " + a->started);
        const int ia = m_a->currentIndex(), ib = m_b->currentIndex();
        reload(); // the new reference rescores the page
        m_a->setCurrentIndex(ia);
        m_b->setCurrentIndex(ib);
        showHistory();
        m_status->setText(QString("Session %1 is now the case's reference").arg(QString::fromStdString(id)));
        return true;
    } catch (const std::exception& e) {
        m_status->setText(QString("Reference: %1").arg(e.what()));
        return false;
    }
}

bool HistoryDialog::openFirstReport() {
    const HistoryEntry* a = chosen(m_a);
    const std::string html = a ? (std::filesystem::path(a->folder) / "report.html").string() : std::string();
    if (!a || a->state != HistoryEntry::State::Complete || !std::filesystem::exists(html)) {
        m_status->setText(a ? QString("Open report: session %1 has no report (%2)").arg(QString::fromStdString(a->id), QString::fromStdString(a->stateText()))
                            : QString("Open report: the case has no sessions yet"));
        return false;
    }
    auto* d = new ReportDialog(QString::fromStdString(html), this);
    d->setAttribute(Qt::WA_DeleteOnClose);
    d->show();
    return true;
}

} // namespace trephine::app
