// SPDX-License-Identifier: GPL-2.0-or-later
// Every use of ITK for image I/O lives in this one translation unit (ITK's templates are heavy
// to compile on two cores). Plain files go through ImageIOBase directly (no templates); only
// DICOM series use ImageSeriesReader/Writer.
#include <filesystem>
#include <iostream>
#include <sstream>
#include <system_error>

#include <itkGDCMImageIO.h>
#include <itkGDCMSeriesFileNames.h>
#include <itkImage.h>
#include <itkImageSeriesReader.h>
#include <itkImageSeriesWriter.h>
#include <itkMetaDataObject.h>
#include <itkMetaImageIO.h>
#include <itkNiftiImageIO.h>
#include <itkNrrdImageIO.h>

#include "planning/case/image_io.h"
#include "simulation/common/memory.h"
#include <archive_entry.h>
#include <archive.h>
#include <cmath>
#include <cstring>
#include <cctype>
#include <algorithm>
#include <cstdio>
#include <fstream>
#include "planning/case/itk_convert.h"

namespace trephine {
namespace fs = std::filesystem;

namespace {

std::string lower(std::string s) {
    for (char& c : s) c = char(std::tolower(static_cast<unsigned char>(c)));
    return s;
}

bool endsWith(const std::string& s, const std::string& suffix) {
    return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

PixelType fromItk(itk::IOComponentEnum c, const std::string& path) {
    using C = itk::IOComponentEnum;
    switch (c) {
    case C::UCHAR: return PixelType::UInt8;
    case C::SHORT: return PixelType::Int16;
    case C::USHORT: return PixelType::UInt16;
    case C::INT: return PixelType::Int32;
    case C::FLOAT: return PixelType::Float32;
    default: break;
    }
    throw Error(path + ": unsupported pixel type '" + itk::ImageIOBase::GetComponentTypeAsString(c) +
                "' (supported: uint8, int16, uint16, int32, float32)");
}

itk::IOComponentEnum toItk(PixelType t) {
    using C = itk::IOComponentEnum;
    switch (t) {
    case PixelType::UInt8: return C::UCHAR;
    case PixelType::Int16: return C::SHORT;
    case PixelType::UInt16: return C::USHORT;
    case PixelType::Int32: return C::INT;
    case PixelType::Float32: return C::FLOAT;
    }
    return C::UNKNOWNCOMPONENTTYPE;
}

/// Reads a plain file through the given ImageIO: header, checks, then the buffer.
/// MetaIO (ITK 5.2) loops forever or leaks on some malformed headers (found by fuzz_itk_image):
/// the header is checked here first. Every line up to ElementDataFile must read "Key = value";
/// NDims (1–8) must come before DimSize, which needs NDims positive integers; ElementType must
/// be a MET_ type. Throws Error naming the file and line.
void checkMetaImageHeader(const std::string& path) {
    std::ifstream f(path, std::ios::binary);
    if (!f) throw Error(path + ": cannot open");
    std::string line;
    int lineNo = 0, ndims = 0;
    bool dimSize = false, type = false;
    auto bad = [&](const std::string& why) { throw Error(path + ":" + std::to_string(lineNo) + ": malformed MetaImage header: " + why); };
    while (std::getline(f, line)) {
        ++lineNo;
        if (lineNo > 200) bad("no ElementDataFile within 200 lines");
        if (!line.empty() && line.back() == '\r') line.pop_back();
        // A MetaImage header is ASCII text: a NUL or other control byte in it sends MetaIO's
        // C-string parsing past its buffers (heap overflow in MET_StringToWordArray, found by
        // fuzz_itk_image), so such a header is refused here, naming the byte.
        for (unsigned char c : line)
            if ((c < 0x20 && c != '\t') || c >= 0x7f) {
                char hex[8];
                std::snprintf(hex, sizeof hex, "0x%02x", unsigned(c));
                bad(std::string("non-text byte ") + hex + " (the header must be ASCII text)");
            }
        if (line.find_first_not_of(" \t") == std::string::npos) continue;
        const auto eq = line.find('=');
        if (eq == std::string::npos) bad("expected 'Key = value'");
        std::string key = line.substr(0, eq), value = line.substr(eq + 1);
        auto trim = [](std::string& s) {
            const auto a = s.find_first_not_of(" \t"), b = s.find_last_not_of(" \t");
            s = a == std::string::npos ? std::string() : s.substr(a, b - a + 1);
        };
        trim(key);
        trim(value);
        if (key.empty() || !std::all_of(key.begin(), key.end(), [](char c) { return std::isalnum((unsigned char)c) || c == '_'; }))
            bad("bad key '" + key + "'");
        if (key == "NDims") {
            std::istringstream v(value);
            if (!(v >> ndims) || ndims < 1 || ndims > 8) bad("NDims must be 1 to 8");
        } else if (key == "DimSize") {
            if (ndims == 0) bad("DimSize before NDims");
            std::istringstream v(value);
            long long d = 0;
            int n = 0;
            while (v >> d) {
                if (d < 1) bad("DimSize values must be positive");
                ++n;
            }
            if (n != ndims) bad("DimSize has " + std::to_string(n) + " values for NDims " + std::to_string(ndims));
            dimSize = true;
        } else if (key == "ElementType") {
            if (value.rfind("MET_", 0) != 0) bad("ElementType '" + value + "' is not a MET_ type");
            type = true;
        } else if (key == "ElementDataFile") {
            if (!dimSize || !type) bad("ElementDataFile before DimSize and ElementType");
            return;
        }
    }
    bad("no ElementDataFile line");
}

/// ITK 5.2's NIfTI reader runs an SVD on the header's orientation, which never ends when the
/// quaternion or the sform holds NaN or infinity (found by fuzz_itk_image). The NIfTI-1 header's
/// numbers are checked here first (dims, pixdim, quatern, srow: finite; dims positive). .nii.gz
/// headers are read through libarchive's gzip filter.
void checkNiftiHeader(const std::string& path, bool gz) {
    unsigned char h[348] = {};
    std::size_t got = 0;
    if (gz) {
        archive* a = archive_read_new();
        archive_read_support_filter_gzip(a);
        archive_read_support_format_raw(a);
        archive_entry* e = nullptr;
        if (archive_read_open_filename(a, path.c_str(), 1 << 14) == ARCHIVE_OK && archive_read_next_header(a, &e) == ARCHIVE_OK)
            while (got < sizeof h) {
                const la_ssize_t n = archive_read_data(a, h + got, sizeof h - got);
                if (n <= 0) break;
                got += std::size_t(n);
            }
        archive_read_free(a);
    } else {
        std::ifstream f(path, std::ios::binary);
        f.read(reinterpret_cast<char*>(h), sizeof h);
        got = std::size_t(f.gcount());
    }
    if (got < sizeof h) throw Error(path + ": NIfTI header is truncated (" + std::to_string(got) + " of 348 bytes)");
    std::int32_t size;
    std::memcpy(&size, h, 4);
    const bool swap = size != 348;
    auto i16 = [&](int off) {
        std::uint16_t v;
        std::memcpy(&v, h + off, 2);
        if (swap) v = std::uint16_t(v >> 8 | v << 8);
        return std::int16_t(v);
    };
    auto f32 = [&](int off) {
        std::uint32_t v;
        std::memcpy(&v, h + off, 4);
        if (swap) v = __builtin_bswap32(v);
        float r;
        std::memcpy(&r, &v, 4);
        return r;
    };
    if (swap && std::int32_t(__builtin_bswap32(std::uint32_t(size))) != 348)
        throw Error(path + ": not a NIfTI-1 file (header size " + std::to_string(size) + ", expected 348)");
    const int nd = i16(40);
    if (nd < 1 || nd > 7) throw Error(path + ": NIfTI header has " + std::to_string(nd) + " dimensions (1 to 7 allowed)");
    for (int d = 1; d <= nd; ++d)
        if (i16(40 + 2 * d) < 1) throw Error(path + ": NIfTI header: dimension " + std::to_string(d) + " is not positive");
    for (int k = 0; k < 8; ++k)
        if (!std::isfinite(f32(76 + 4 * k))) throw Error(path + ": NIfTI header: pixdim holds NaN or infinity");
    for (int off : {108, 112, 116}) // vox_offset, scl_slope, scl_inter
        if (!std::isfinite(f32(off))) throw Error(path + ": NIfTI header: a scaling or offset field is NaN or infinite");
    for (int k = 0; k < 6; ++k) // quatern_b/c/d, qoffset_x/y/z
        if (!std::isfinite(f32(256 + 4 * k))) throw Error(path + ": NIfTI header: the qform orientation holds NaN or infinity");
    for (int k = 0; k < 12; ++k) // srow_x/y/z
        if (!std::isfinite(f32(280 + 4 * k))) throw Error(path + ": NIfTI header: the sform matrix holds NaN or infinity");
    // Implausible but finite orientations hang the SVD as well (1e27 in a matrix, a zero
    // determinant): voxel sizes up to 10 m, positions within 10 km, a matrix that inverts.
    const int qcode = i16(252), scode = i16(254);
    auto bad = [&](const char* what) { throw Error(path + ": NIfTI header: implausible " + std::string(what)); };
    if (qcode > 0) {
        for (int k = 1; k <= 3; ++k)
            if (!(std::abs(f32(76 + 4 * k)) > 1e-6f && std::abs(f32(76 + 4 * k)) < 1e4f)) bad("voxel size (pixdim)");
        const double b = f32(256), c = f32(260), d = f32(264);
        if (b * b + c * c + d * d > 1.0 + 1e-4) bad("qform quaternion (|b,c,d| > 1)");
        for (int k = 0; k < 3; ++k)
            if (std::abs(f32(268 + 4 * k)) > 1e7f) bad("qform offset");
    }
    if (scode > 0) {
        double m[3][3];
        for (int r = 0; r < 3; ++r) {
            for (int k = 0; k < 3; ++k) {
                m[r][k] = f32(280 + 16 * r + 4 * k);
                if (std::abs(m[r][k]) > 1e4) bad("sform matrix (voxel size over 10 m)");
            }
            if (std::abs(f32(280 + 16 * r + 12)) > 1e7f) bad("sform offset");
        }
        const double det = m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0]) +
                           m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
        if (!(std::abs(det) > 1e-12)) bad("sform matrix (singular)");
    }
}

LoadedImage readWithIo(itk::ImageIOBase* io, const std::string& path, const std::string& format) {
    LoadedImage out;
    out.meta.format = format;
    try {
        if (!io->CanReadFile(path.c_str()))
            throw Error(path + ": not a readable " + format + " file (bad header or unsupported variant)");
        io->SetFileName(path);
        io->ReadImageInformation();
    } catch (const itk::ExceptionObject& e) {
        throw Error(path + ": cannot read " + format + " header: " + e.GetDescription());
    }
    const unsigned nd = io->GetNumberOfDimensions();
    if (nd < 3) throw Error(path + ": is a " + std::to_string(nd) + "D image, expected a 3D volume");
    for (unsigned d = 3; d < nd; ++d)
        if (io->GetDimensions(d) != 1)
            throw Error(path + ": is a " + std::to_string(nd) + "D image (time series?), expected a 3D volume");
    if (io->GetNumberOfComponents() != 1)
        throw Error(path + ": unsupported pixel type: " + std::to_string(io->GetNumberOfComponents()) +
                    " components per voxel (" + io->GetPixelTypeAsString(io->GetPixelType()) +
                    "), expected a scalar volume");
    const PixelType type = fromItk(io->GetComponentType(), path);
    ImageGeometry g;
    for (unsigned a = 0; a < 3; ++a) {
        const auto n = io->GetDimensions(a);
        g.dims[int(a)] = n > std::size_t(kMaxImageDim) ? kMaxImageDim + 1 : int(n);
        g.spacing[int(a)] = io->GetSpacing(a);
        g.origin[int(a)] = io->GetOrigin(a);
        const std::vector<double> col = io->GetDirection(a);
        for (unsigned r = 0; r < 3; ++r) g.direction[int(a)][int(r)] = r < col.size() ? col[r] : 0.0;
    }
    g.validate(path);
    try {
        out.image = Image(g, type); // checks the memory before allocating
    } catch (const Error& e) {
        throw Error(path + ": " + e.what());
    }
    const std::size_t expectBytes = out.image.byteSize();
    if (std::size_t(io->GetImageSizeInBytes()) != expectBytes)
        throw Error(path + ": header describes " + std::to_string(io->GetImageSizeInBytes()) + " bytes, expected " +
                    std::to_string(expectBytes));
    try {
        itk::ImageIORegion region(nd);
        for (unsigned d = 0; d < nd; ++d) {
            region.SetIndex(d, 0);
            region.SetSize(d, io->GetDimensions(d));
        }
        io->SetIORegion(region);
        // MetaIO reports a short read on std::cerr and returns normally; catch what it says.
        std::ostringstream said;
        std::streambuf* old = std::cerr.rdbuf(said.rdbuf());
        try {
            io->Read(out.image.data());
        } catch (...) {
            std::cerr.rdbuf(old);
            throw;
        }
        std::cerr.rdbuf(old);
        if (said.str().find("not read completely") != std::string::npos ||
            said.str().find("rror") != std::string::npos)
            throw Error(path + ": the voxel data is truncated or corrupt (" + said.str().substr(0, 200) + ")");
    } catch (const Error&) {
        throw;
    } catch (const itk::ExceptionObject& e) {
        throw Error(path + ": cannot read the voxel data (truncated or corrupt file?): " + e.GetDescription());
    } catch (const std::exception& e) {
        // The readers' own library code may throw the standard library's exceptions (MetaIO on
        // a mangled data-file field, found by fuzz_itk_image): still a clear rejection.
        throw Error(path + ": cannot read the voxel data (corrupt header or data-file field?): " + e.what());
    }
    return out;
}

template <class T> using Vol = itk::Image<T, 3>;

} // namespace

std::vector<DicomSeries> listDicomSeries(const std::string& folder) {
    std::error_code ec;
    if (!fs::is_directory(folder, ec)) throw Error(folder + ": not a folder (expected a DICOM series folder)");
    std::vector<DicomSeries> out;
    try {
        auto names = itk::GDCMSeriesFileNames::New();
        names->SetUseSeriesDetails(false);
        names->SetDirectory(folder);
        for (const std::string& uid : names->GetSeriesUIDs()) {
            DicomSeries s;
            s.uid = uid;
            const auto& files = names->GetFileNames(uid);
            s.fileCount = files.size();
            if (!files.empty()) {
                auto io = itk::GDCMImageIO::New();
                io->SetFileName(files.front());
                io->ReadImageInformation();
                std::string desc;
                if (itk::ExposeMetaData<std::string>(io->GetMetaDataDictionary(), "0008|103e", desc))
                    s.description = desc;
            }
            out.push_back(std::move(s));
        }
    } catch (const itk::ExceptionObject& e) {
        throw Error(folder + ": cannot scan the DICOM folder: " + e.GetDescription());
    }
    return out;
}

LoadedImage readDicomSeries(const std::string& folder, const std::string& seriesUid, const ProgressFn& progress) {
    const std::vector<DicomSeries> series = listDicomSeries(folder);
    if (series.empty()) throw Error(folder + ": holds no DICOM series");
    std::string uid = seriesUid;
    if (uid.empty()) {
        if (series.size() > 1) {
            std::ostringstream s;
            s << folder << ": holds " << series.size() << " DICOM series; choose one by UID:";
            for (const auto& x : series) s << "\n  " << x.uid << " (" << x.fileCount << " files" << (x.description.empty() ? "" : ", ") << x.description << ")";
            throw Error(s.str());
        }
        uid = series.front().uid;
    } else if (std::none_of(series.begin(), series.end(), [&](const DicomSeries& s) { return s.uid == uid; })) {
        throw Error(folder + ": holds no DICOM series with UID " + uid);
    }
    auto names = itk::GDCMSeriesFileNames::New();
    names->SetUseSeriesDetails(false);
    names->SetDirectory(folder);
    const auto files = names->GetFileNames(uid);
    if (files.size() < 2) throw Error(folder + ": series " + uid + " has fewer than 2 slices, expected a volume");
    using Reader = itk::ImageSeriesReader<Vol<float>>;
    auto reader = Reader::New();
    auto io = itk::GDCMImageIO::New();
    reader->SetImageIO(io);
    reader->SetFileNames(files);
    if (progress) progress(0.0, "reading DICOM series " + uid);
    // Estimate before ITK allocates: one slice's header gives rows × columns; the reader holds
    // the series as float, and we keep a copy (int16 or float) besides.
    try {
        auto first = itk::GDCMImageIO::New();
        first->SetFileName(files.front());
        first->ReadImageInformation();
        const std::size_t slice = std::size_t(first->GetDimensions(0)) * std::size_t(first->GetDimensions(1));
        checkAllocation(slice * files.size() * (sizeof(float) + sizeof(float)),
                        "DICOM series " + uid + " (" + std::to_string(first->GetDimensions(0)) + "×" +
                            std::to_string(first->GetDimensions(1)) + "×" + std::to_string(files.size()) + ")");
    } catch (const itk::ExceptionObject& e) {
        throw Error(folder + ": cannot read DICOM file " + files.front() + ": " + e.GetDescription());
    } catch (const Error& e) {
        throw Error(folder + ": " + e.what());
    }
    try {
        reader->Update();
    } catch (const itk::ExceptionObject& e) {
        throw Error(folder + ": cannot read DICOM series " + uid + ": " + e.GetDescription());
    }
    Vol<float>* im = reader->GetOutput();
    ImageGeometry g;
    const auto size = im->GetLargestPossibleRegion().GetSize();
    for (unsigned a = 0; a < 3; ++a) {
        g.dims[int(a)] = int(size[a]);
        g.spacing[int(a)] = im->GetSpacing()[a];
        g.origin[int(a)] = im->GetOrigin()[a];
        for (unsigned r = 0; r < 3; ++r) g.direction[int(a)][int(r)] = im->GetDirection()[r][a];
    }
    g.validate(folder);
    const float* src = im->GetBufferPointer();
    const std::size_t n = g.voxelCount();
    // Rescaled DICOM values arrive as float; keep int16 when every value is an int16 (CT in HU).
    bool integral = true;
    for (std::size_t i = 0; i < n && integral; ++i)
        integral = src[i] == float(int(src[i])) && src[i] >= -32768.f && src[i] <= 32767.f;
    LoadedImage out;
    std::string modality;
    itk::ExposeMetaData<std::string>(io->GetMetaDataDictionary(), "0008|0060", modality);
    while (!modality.empty() && modality.back() == ' ') modality.pop_back();
    const Modality m = modality == "CT" ? Modality::CT : modality == "MR" ? Modality::MR : Modality::Unknown;
    if (integral) {
        std::vector<std::int16_t> v(n);
        for (std::size_t i = 0; i < n; ++i) v[i] = std::int16_t(src[i]);
        out.image = Image(g, std::move(v), m);
    } else {
        out.image = Image(g, std::vector<float>(src, src + n), m);
    }
    out.meta.format = "dicom";
    out.meta.seriesUid = uid;
    itk::ExposeMetaData<std::string>(io->GetMetaDataDictionary(), "0008|103e", out.meta.description);
    if (progress) progress(1.0, "reading DICOM series " + uid);
    return out;
}

LoadedImage readImage(const std::string& path, const ProgressFn& progress) {
    std::error_code ec;
    if (!fs::exists(path, ec)) throw Error(path + ": file not found");
    if (fs::is_directory(path, ec)) return readDicomSeries(path, {}, progress);
    if (fs::file_size(path, ec) == 0) throw Error(path + ": file is empty");
    const std::string l = lower(path);
    if (endsWith(l, ".inv3")) return readInv3(path, progress);
    LoadedImage r;
    if (progress) progress(0.0, "reading " + path);
    if (endsWith(l, ".nii") || endsWith(l, ".nii.gz") || endsWith(l, ".hdr")) {
        checkNiftiHeader(path, endsWith(l, ".gz"));
        auto io = itk::NiftiImageIO::New();
        r = readWithIo(io, path, "nifti");
    } else if (endsWith(l, ".nrrd") || endsWith(l, ".nhdr")) {
        auto io = itk::NrrdImageIO::New();
        r = readWithIo(io, path, "nrrd");
        const itk::MetaDataDictionary& d = io->GetMetaDataDictionary();
        for (const std::string& key : d.GetKeys()) {
            std::string v;
            if (key.rfind("ITK_", 0) != 0 && key.rfind("NRRD_", 0) != 0 && itk::ExposeMetaData<std::string>(d, key, v))
                r.meta.keyValues.push_back({key, v});
        }
    } else if (endsWith(l, ".mha") || endsWith(l, ".mhd")) {
        checkMetaImageHeader(path);
        auto io = itk::MetaImageIO::New();
        r = readWithIo(io, path, "metaimage");
    } else if (endsWith(l, ".dcm")) {
        throw Error(path + ": is a single DICOM file; open its folder to read the series");
    } else {
        throw Error(path + ": unknown file type (supported: .inv3, .nii, .nii.gz, .nrrd, .nhdr, .mha, .mhd, DICOM folder)");
    }
    if (progress) progress(1.0, "reading " + path);
    return r;
}

void writeImage(const Image& image, const std::string& path, bool compress, const std::vector<std::pair<std::string, std::string>>& keyValues) {
    const std::string l = lower(path);
    itk::ImageIOBase::Pointer io;
    if (endsWith(l, ".nrrd")) io = itk::NrrdImageIO::New();
    else if (endsWith(l, ".mha")) io = itk::MetaImageIO::New();
    else throw Error(path + ": can only write .nrrd or .mha");
    if (image.empty()) throw Error(path + ": refusing to write an empty image");
    const ImageGeometry& g = image.geometry();
    writeAtomically(path, [&](const std::string& tmp) {
        try {
            io->SetNumberOfDimensions(3);
            itk::ImageIORegion region(3);
            for (unsigned a = 0; a < 3; ++a) {
                io->SetDimensions(a, itk::SizeValueType(g.dims[int(a)]));
                io->SetSpacing(a, g.spacing[int(a)]);
                io->SetOrigin(a, g.origin[int(a)]);
                std::vector<double> col{g.direction[int(a)][0], g.direction[int(a)][1], g.direction[int(a)][2]};
                io->SetDirection(a, col);
                region.SetIndex(a, 0);
                region.SetSize(a, itk::SizeValueType(g.dims[int(a)]));
            }
            io->SetIORegion(region);
            io->SetPixelType(itk::IOPixelEnum::SCALAR);
            io->SetNumberOfComponents(1);
            io->SetComponentType(toItk(image.pixelType()));
            io->SetUseCompression(compress);
            for (const auto& kv : keyValues) itk::EncapsulateMetaData<std::string>(io->GetMetaDataDictionary(), kv.first, kv.second);
            io->SetFileName(tmp);
            io->WriteImageInformation();
            io->Write(image.data());
        } catch (const itk::ExceptionObject& e) {
            throw Error(path + ": cannot write: " + e.GetDescription());
        }
        std::error_code ec;
        if (fs::file_size(tmp, ec) == 0 || ec) throw Error(path + ": cannot write: nothing was written (disk full?)");
    });
}

void writeDicomSeries(const Image& image, const std::string& folder, const std::string& seriesUid,
                      const std::string& description) {
    if (image.pixelType() != PixelType::Int16) throw Error(folder + ": DICOM export supports int16 volumes only");
    std::error_code ec;
    fs::create_directories(folder, ec);
    if (ec) throw Error(folder + ": cannot create folder: " + ec.message());
    using Vol3 = Vol<std::int16_t>;
    using Vol2 = itk::Image<std::int16_t, 2>;
    auto im = toItkImage<Vol3>(image);
    const ImageGeometry& g = image.geometry();
    auto io = itk::GDCMImageIO::New();
    io->KeepOriginalUIDOn();
    using Writer = itk::ImageSeriesWriter<Vol3, Vol2>;
    auto w = Writer::New();
    w->SetInput(im);
    w->SetImageIO(io);
    std::vector<std::string> names;
    typename Writer::DictionaryArrayType dicts;
    std::vector<std::unique_ptr<itk::MetaDataDictionary>> owned;
    const std::string studyUid = seriesUid + ".1";
    for (int k = 0; k < g.dims.z; ++k) {
        auto d = std::make_unique<itk::MetaDataDictionary>();
        std::ostringstream pos, ori, num;
        pos.precision(10);
        ori.precision(10);
        const glm::dvec3 p = g.indexToPatient({0, 0, k});
        pos << p.x << "\\" << p.y << "\\" << p.z;
        ori << g.direction[0][0] << "\\" << g.direction[0][1] << "\\" << g.direction[0][2] << "\\"
            << g.direction[1][0] << "\\" << g.direction[1][1] << "\\" << g.direction[1][2];
        num << (k + 1);
        itk::EncapsulateMetaData<std::string>(*d, "0020|000e", seriesUid);
        itk::EncapsulateMetaData<std::string>(*d, "0020|000d", studyUid);
        itk::EncapsulateMetaData<std::string>(*d, "0008|0018", seriesUid + "." + num.str());
        itk::EncapsulateMetaData<std::string>(*d, "0008|103e", description);
        itk::EncapsulateMetaData<std::string>(*d, "0008|0060", image.modality() == Modality::CT ? "CT" : "OT");
        itk::EncapsulateMetaData<std::string>(*d, "0020|0032", pos.str());
        itk::EncapsulateMetaData<std::string>(*d, "0020|0037", ori.str());
        itk::EncapsulateMetaData<std::string>(*d, "0020|0013", num.str());
        itk::EncapsulateMetaData<std::string>(*d, "0018|0050", std::to_string(g.spacing.z));
        itk::EncapsulateMetaData<std::string>(*d, "0028|0004", "MONOCHROME2");
        dicts.push_back(d.get());
        owned.push_back(std::move(d));
        // File names carry a hash of the series UID, so several series can share a folder.
        names.push_back((fs::path(folder) / ("s" + std::to_string(std::hash<std::string>{}(seriesUid) % 100000) + "_" +
                                             std::to_string(1000 + k) + ".dcm"))
                            .string());
    }
    w->SetMetaDataDictionaryArray(&dicts);
    w->SetFileNames(names);
    try {
        w->Update();
    } catch (const itk::ExceptionObject& e) {
        throw Error(folder + ": cannot write DICOM series: " + e.GetDescription());
    }
}

} // namespace trephine
