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
    out.image = Image(g, type);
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
    } catch (const itk::ExceptionObject& e) {
        throw Error(path + ": cannot read the voxel data (truncated or corrupt file?): " + e.GetDescription());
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
        auto io = itk::NiftiImageIO::New();
        r = readWithIo(io, path, "nifti");
    } else if (endsWith(l, ".nrrd") || endsWith(l, ".nhdr")) {
        auto io = itk::NrrdImageIO::New();
        r = readWithIo(io, path, "nrrd");
    } else if (endsWith(l, ".mha") || endsWith(l, ".mhd")) {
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

void writeImage(const Image& image, const std::string& path, bool compress) {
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
