// SPDX-License-Identifier: GPL-2.0-or-later
// InVesalius 3 project reader: a gzip-compressed tar holding main.plist (XML plist) and a raw
// little-endian array (shape [slices, rows, columns], x fastest). See shared/DATA.md.
#include <archive.h>
#include <archive_entry.h>

#include <bit>
#include <cstring>
#include <filesystem>
#include <memory>
#include <sstream>

#include "planning/case/image_io.h"
#include "planning/case/plist.h"

namespace trephine {
namespace {

namespace fs = std::filesystem;

struct ArchiveCloser {
    void operator()(archive* a) const { archive_read_free(a); }
};
using ArchivePtr = std::unique_ptr<archive, ArchiveCloser>;

std::string baseName(const char* entryPath) {
    std::string s = entryPath ? entryPath : "";
    auto slash = s.find_last_of('/');
    return slash == std::string::npos ? s : s.substr(slash + 1);
}

/// libarchive's message; it has none for some failures (e.g. an input it cannot classify).
std::string archiveMessage(archive* a) {
    const char* m = archive_error_string(a);
    return m ? m : "unrecognised archive format";
}

ArchivePtr openArchive(const std::string& path) {
    ArchivePtr a(archive_read_new());
    archive_read_support_filter_gzip(a.get());
    archive_read_support_filter_none(a.get());
    archive_read_support_format_tar(a.get());
    if (archive_read_open_filename(a.get(), path.c_str(), 1 << 16) != ARCHIVE_OK)
        throw Error(path + ": cannot open as an InVesalius project (" + archiveMessage(a.get()) + ")");
    return a;
}

[[noreturn]] void archiveError(const std::string& path, archive* a, const std::string& doing) {
    throw Error(path + ": not a valid InVesalius project: archive is truncated or corrupt while " + doing + " (" +
                archiveMessage(a) + ")");
}

std::string readEntryText(const std::string& path, archive* a, const std::string& name, std::size_t maxBytes) {
    std::string out;
    char buf[8192];
    for (;;) {
        la_ssize_t n = archive_read_data(a, buf, sizeof buf);
        if (n < 0) archiveError(path, a, "reading " + name);
        if (n == 0) break;
        out.append(buf, std::size_t(n));
        if (out.size() > maxBytes) throw Error(path + ": " + name + " is implausibly large for a plist");
    }
    return out;
}

struct MatrixInfo {
    std::string filename;
    PixelType type = PixelType::Int16;
    glm::ivec3 dims{0}; // x, y, z
};

[[maybe_unused]] void swapBytes(void* data, std::size_t count, std::size_t size) {
    auto* p = static_cast<unsigned char*>(data);
    for (std::size_t i = 0; i < count; ++i, p += size)
        for (std::size_t a = 0, b = size - 1; a < b; ++a, --b) std::swap(p[a], p[b]);
}

} // namespace

LoadedImage readInv3(const std::string& path, const ProgressFn& progress) {
    std::error_code ec;
    if (!fs::exists(path, ec)) throw Error(path + ": file not found");
    if (fs::is_directory(path, ec)) throw Error(path + ": is a folder, expected an InVesalius .inv3 file");

    // Pass 1: main.plist (InVesalius writes it first, so this pass stops almost at once).
    plist::Value meta;
    {
        ArchivePtr a = openArchive(path);
        archive_entry* e = nullptr;
        bool found = false;
        for (;;) {
            int r = archive_read_next_header(a.get(), &e);
            if (r == ARCHIVE_EOF) break;
            if (r != ARCHIVE_OK && r != ARCHIVE_WARN) archiveError(path, a.get(), "listing its entries");
            if (baseName(archive_entry_pathname(e)) == "main.plist") {
                meta = plist::parse(readEntryText(path, a.get(), "main.plist", 1 << 20), path + ": main.plist");
                found = true;
                break;
            }
        }
        if (!found) throw Error(path + ": not an InVesalius project: the archive holds no main.plist");
    }
    if (!meta.isDict()) throw Error(path + ": main.plist: top level is not a dict");

    auto need = [&](const plist::Value* v, const char* key) -> const plist::Value& {
        if (!v) throw Error(path + ": main.plist: missing '" + key + "'");
        return *v;
    };
    const plist::Value& matrix = need(meta.find("matrix"), "matrix");
    MatrixInfo mi;
    {
        const plist::Value& fn = need(matrix.find("filename"), "matrix.filename");
        if (!fn.string() || fn.string()->empty()) throw Error(path + ": main.plist: matrix.filename is not a string");
        mi.filename = *fn.string();
        const plist::Value& dt = need(matrix.find("dtype"), "matrix.dtype");
        if (!dt.string()) throw Error(path + ": main.plist: matrix.dtype is not a string");
        try {
            mi.type = pixelTypeFromString(*dt.string());
        } catch (const Error& err) {
            throw Error(path + ": " + err.what());
        }
        const plist::Value& shape = need(matrix.find("shape"), "matrix.shape");
        if (!shape.array() || shape.array()->size() != 3)
            throw Error(path + ": main.plist: matrix.shape must be an array of 3 integers [slices, rows, columns]");
        for (int a = 0; a < 3; ++a) {
            auto n = (*shape.array())[std::size_t(a)].number();
            if (!n || *n != double((long long)(*n)) || *n < -1e9 || *n > 1e9)
                throw Error(path + ": main.plist: matrix.shape holds a non-integer");
            mi.dims[2 - a] = int(*n);
        }
    }
    ImageGeometry g;
    g.dims = mi.dims;
    const plist::Value& sp = need(meta.find("spacing"), "spacing");
    if (!sp.array() || sp.array()->size() != 3) throw Error(path + ": main.plist: spacing must be an array of 3 numbers");
    for (int a = 0; a < 3; ++a) {
        auto s = (*sp.array())[std::size_t(a)].number();
        if (!s) throw Error(path + ": main.plist: spacing holds a non-number");
        g.spacing[a] = *s;
    }
    if (const plist::Value* o = meta.find("orientation")) {
        auto n = o->number();
        if (!n || *n != 1.0)
            throw Error(path + ": main.plist: orientation " + (n ? std::to_string(int(*n)) : std::string("?")) +
                        " is not supported (only axial projects, orientation 1)");
    }
    // Frame (stated in image_io.h): i → Left, j → Anterior (−P), k → Superior.
    g.direction = directionFromColumns({1, 0, 0}, {0, -1, 0}, {0, 0, 1});
    g.origin = glm::dvec3(0.0);
    g.origin = -(g.centre() - g.origin);
    g.validate(path);

    LoadedImage out;
    out.meta.format = "inv3";
    if (const plist::Value* n = meta.find("name"); n && n->string()) out.meta.description = *n->string();
    if (const plist::Value* wl = meta.find("window_level")) out.meta.windowLevel = wl->number();
    if (const plist::Value* ww = meta.find("window_width")) out.meta.windowWidth = ww->number();
    if (const plist::Value* sr = meta.find("scalar_range"); sr && sr->array() && sr->array()->size() == 2) {
        auto lo = (*sr->array())[0].number(), hi = (*sr->array())[1].number();
        if (lo && hi) out.meta.statedRange = std::make_pair(*lo, *hi);
    }
    Modality modality = Modality::Unknown;
    if (const plist::Value* m = meta.find("modality"); m && m->string()) modality = modalityFromString(*m->string());
    try {
        out.image = Image(g, mi.type, modality); // checks the memory before allocating
    } catch (const Error& e) {
        throw Error(path + ": " + e.what());
    }

    // Pass 2: the raw array, streamed straight into the image buffer.
    const std::size_t expected = out.image.byteSize();
    ArchivePtr a = openArchive(path);
    archive_entry* e = nullptr;
    bool found = false;
    for (;;) {
        int r = archive_read_next_header(a.get(), &e);
        if (r == ARCHIVE_EOF) break;
        if (r != ARCHIVE_OK && r != ARCHIVE_WARN) archiveError(path, a.get(), "looking for " + mi.filename);
        if (baseName(archive_entry_pathname(e)) != mi.filename) continue;
        found = true;
        if (archive_entry_size_is_set(e) && std::size_t(archive_entry_size(e)) != expected) {
            std::ostringstream s;
            s << path << ": " << mi.filename << " holds " << archive_entry_size(e) << " bytes but shape "
              << g.dims.z << "x" << g.dims.y << "x" << g.dims.x << " of " << toString(mi.type) << " needs "
              << expected;
            throw Error(s.str());
        }
        auto* dst = static_cast<char*>(out.image.data());
        std::size_t got = 0;
        while (got < expected) {
            la_ssize_t n = archive_read_data(a.get(), dst + got, std::min<std::size_t>(expected - got, 1 << 20));
            if (n < 0) archiveError(path, a.get(), "reading " + mi.filename);
            if (n == 0) break;
            got += std::size_t(n);
            if (progress) progress(double(got) / double(expected), "reading " + mi.filename);
        }
        if (got != expected)
            throw Error(path + ": " + mi.filename + " ends after " + std::to_string(got) + " of " +
                        std::to_string(expected) + " bytes (truncated)");
        break;
    }
    if (!found) throw Error(path + ": the archive holds no '" + mi.filename + "' named by main.plist");
    if constexpr (std::endian::native == std::endian::big)
        swapBytes(out.image.data(), std::size_t(g.voxelCount()), pixelSize(mi.type));
    return out;
}

} // namespace trephine
