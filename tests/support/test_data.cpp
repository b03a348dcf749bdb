// SPDX-License-Identifier: GPL-2.0-or-later
#include "tests/support/test_data.h"
#include "simulation/common/error.h"

#include <archive.h>
#include <archive_entry.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <unistd.h>

namespace trephine::test {
namespace fs = std::filesystem;

std::string scratchDir(const std::string& name) {
    const char* t = std::getenv("TMPDIR");
    fs::path p = fs::path(t && *t ? t : "/tmp") / ("trephine-test-" + std::to_string(::getpid())) / name;
    fs::remove_all(p);
    fs::create_directories(p);
    return p.string();
}

void writeTarGz(const std::string& path, const std::vector<TarEntry>& entries) {
    archive* a = archive_write_new();
    archive_write_add_filter_gzip(a);
    archive_write_set_format_pax_restricted(a);
    if (archive_write_open_filename(a, path.c_str()) != ARCHIVE_OK) throw std::runtime_error("cannot write " + path);
    for (const TarEntry& e : entries) {
        archive_entry* en = archive_entry_new();
        archive_entry_set_pathname(en, ("tmpfolder/" + e.name).c_str());
        archive_entry_set_size(en, la_int64_t(e.data.size()));
        archive_entry_set_filetype(en, AE_IFREG);
        archive_entry_set_perm(en, 0644);
        archive_write_header(a, en);
        archive_write_data(a, e.data.data(), e.data.size());
        archive_entry_free(en);
    }
    archive_write_close(a);
    archive_write_free(a);
}

std::string inv3Plist(const std::string& dtype, int slices, int rows, int cols, double sx, double sy, double sz,
                      const std::string& filename) {
    std::ostringstream s;
    s << R"(<?xml version="1.0" encoding="UTF-8"?>
<!DOCTYPE plist PUBLIC "-//Apple Computer//DTD PLIST 1.0//EN" "http://www.apple.com/DTDs/PropertyList-1.0.dtd">
<plist version="1.0">
<dict>
	<key>matrix</key>
	<dict>
		<key>dtype</key><string>)"
      << dtype << R"(</string>
		<key>filename</key><string>)"
      << filename << R"(</string>
		<key>shape</key><array><integer>)"
      << slices << "</integer><integer>" << rows << "</integer><integer>" << cols << R"(</integer></array>
	</dict>
	<key>modality</key><string>CT</string>
	<key>name</key><string>synthetic</string>
	<key>orientation</key><integer>1</integer>
	<key>spacing</key><array><real>)"
      << sx << "</real><real>" << sy << "</real><real>" << sz << R"(</real></array>
</dict>
</plist>
)";
    return s.str();
}

std::string defaultCaseDir() {
    const char* c = std::getenv("TREPHINE_TEST_CASE");
    return c ? c : "";
}

std::string readFile(const std::string& path) {
    std::ifstream f(path, std::ios::binary);
    std::ostringstream s;
    s << f.rdbuf();
    return s.str();
}

void writeFile(const std::string& path, const std::string& data) {
    std::ofstream f(path, std::ios::binary | std::ios::trunc);
    f << data;
}

std::string errorOf(const std::function<void()>& f) {
    try {
        f();
    } catch (const Error& e) {
        return e.what();
    }
    return {};
}

} // namespace trephine::test
