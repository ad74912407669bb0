// SPDX-License-Identifier: MIT
#include "sources/slice_source.h"
#include "core/parallel.h"

#include "sources/generators.h"
#include "core/error.h"


#include <algorithm>
#include <cctype>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>

namespace brickcast {

namespace {

class GeneratorSource final : public SliceSource {
public:
    GeneratorSource(std::unique_ptr<Generator> gen, Dims dims, ValueType type)
        : mGen(std::move(gen)), mDims(dims), mType(type)
    {
        checkedVoxelCount(dims, 4, std::string("generator ") + mGen->name());
    }
    Dims dims() const override { return mDims; }
    ValueType type() const override { return mType; }
    std::string description() const override
    {
        return std::string("generator ") + mGen->name() + " " + dimsText(mDims) + " " +
               valueTypeName(mType);
    }
    void readSlab(std::size_t z0, std::size_t count, float* out) override
    {
        readRows(z0, count, 0, mDims.y, out);
    }
    bool readsRows() const override { return true; }
    void readRows(std::size_t z0, std::size_t count, std::size_t y0, std::size_t y1,
                  float* out) override
    {
        const double scale = mType == ValueType::U8 ? 255.0 : mType == ValueType::U16 ? 65535.0 : 1.0;
        const std::size_t nx = mDims.x, ny = y1 - y0;
        // Values go through the volume type, so a u8 store holds exactly what generateVolume makes.
        parallelFor(0, count * ny, [&](std::size_t row) {
            std::size_t k = z0 + row / ny, j = y0 + row % ny;
            for (std::size_t i = 0; i < nx; ++i)
                out[row * nx + i] = float(roundToType(mType, scale * mGen->value(mDims, i, j, k)));
        });
    }

private:
    std::unique_ptr<Generator> mGen;
    Dims mDims;
    ValueType mType;
};

class RawSource final : public SliceSource {
public:
    explicit RawSource(const RawSpec& spec) : mSpec(spec)
    {
        mSize = spec.type == RawType::U8 ? 1 : spec.type == RawType::F32 ? 4 : 2;
        std::size_t n = checkedVoxelCount(spec.dims, mSize, spec.path);
        mIn.open(spec.path, std::ios::binary | std::ios::ate);
        if (!mIn) throw IoError(spec.path + ": cannot open raw volume for reading");
        auto actual = static_cast<unsigned long long>(mIn.tellg());
        if (static_cast<unsigned long long>(spec.offset) >
            std::numeric_limits<unsigned long long>::max() - n * mSize)
            throw ValueError(spec.path + ": header offset " + std::to_string(spec.offset) +
                             " plus " + std::to_string(n * mSize) +
                             " bytes of voxels overflows a file size");
        unsigned long long expected = static_cast<unsigned long long>(spec.offset) + n * mSize;
        if (actual != expected)
            throw FormatError(spec.path + ": expected " + std::to_string(expected) +
                              " bytes (header " + std::to_string(spec.offset) + " + " +
                              dimsText(spec.dims) + " voxels x " + std::to_string(mSize) +
                              " bytes), file has " + std::to_string(actual));
    }
    Dims dims() const override { return mSpec.dims; }
    ValueType type() const override
    {
        return mSpec.type == RawType::U8 ? ValueType::U8 : mSpec.type == RawType::U16 ? ValueType::U16 : ValueType::F32;
    }
    std::array<double, 3> spacing() const override { return mSpec.spacing; }
    std::string description() const override { return "raw " + mSpec.path; }
    void readSlab(std::size_t z0, std::size_t count, float* out) override
    {
        readRows(z0, count, 0, mSpec.dims.y, out);
    }
    bool readsRows() const override { return true; }
    /// One read for each slice's rows (all of them together where the rows are whole slices).
    void readRows(std::size_t z0, std::size_t count, std::size_t y0, std::size_t y1,
                  float* out) override
    {
        const std::size_t nx = mSpec.dims.x, ny = mSpec.dims.y, rows = y1 - y0;
        const std::size_t n = nx * rows * count;
        mBuf.resize(n * mSize);
        const bool whole = rows == ny;
        for (std::size_t k = 0; k < (whole ? 1 : count); ++k) {
            mIn.seekg(std::streamoff(mSpec.offset + ((z0 + k) * ny + y0) * nx * mSize));
            mIn.read(reinterpret_cast<char*>(mBuf.data() + k * nx * rows * mSize),
                     std::streamsize((whole ? n : nx * rows) * mSize));
            if (!mIn)
                throw IoError(mSpec.path + ": read failed at slice " + std::to_string(z0 + k));
        }
        const bool swap = mSpec.endian == Endian::Big && mSize > 1;
        for (std::size_t i = 0; i < n; ++i) {
            std::uint8_t* p = &mBuf[i * mSize];
            if (swap) std::reverse(p, p + mSize);
            switch (mSpec.type) {
            case RawType::U8: out[i] = p[0]; break;
            case RawType::U16: { std::uint16_t v; std::memcpy(&v, p, 2); out[i] = v; break; }
            case RawType::I16: { std::int16_t v; std::memcpy(&v, p, 2); out[i] = v; break; }
            case RawType::F32: std::memcpy(&out[i], p, 4); break;
            }
        }
    }

private:
    RawSpec mSpec;
    std::size_t mSize = 1;
    std::ifstream mIn;
    std::vector<std::uint8_t> mBuf;
};

class InCoreSource final : public SliceSource {
public:
    explicit InCoreSource(const Volume& v) : mVol(v) {}
    Dims dims() const override { return mVol.dims(); }
    ValueType type() const override { return mVol.type(); }
    std::array<double, 3> spacing() const override { return mVol.spacing(); }
    std::string description() const override
    {
        return mVol.description().empty() ? "in-core volume" : mVol.description();
    }
    void readSlab(std::size_t z0, std::size_t count, float* out) override
    {
        readRows(z0, count, 0, mVol.dims().y, out);
    }
    bool readsRows() const override { return true; }
    void readRows(std::size_t z0, std::size_t count, std::size_t y0, std::size_t y1,
                  float* out) override
    {
        const std::size_t nx = mVol.dims().x, ny = mVol.dims().y, row = nx * (y1 - y0);
        for (std::size_t k = 0; k < count; ++k)
            for (std::size_t i = 0; i < row; ++i)
                out[k * row + i] = float(mVol.value(((z0 + k) * ny + y0) * nx + i));
    }

private:
    const Volume& mVol;
};

}  // namespace

namespace {
bool endsWithLower(std::string s, const std::string& suffix)
{
    std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return char(std::tolower(c)); });
    return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}
}  // namespace

SourceKind sourceKind(const std::string& path)
{
    if (endsWithLower(path, ".nrrd") || endsWithLower(path, ".nhdr")) return SourceKind::Nrrd;
    if (endsWithLower(path, ".nii") || endsWithLower(path, ".nii.gz") ||
        endsWithLower(path, ".hdr"))
        return SourceKind::Nifti;
    if (endsWithLower(path, ".tif") || endsWithLower(path, ".tiff")) return SourceKind::Tiff;
    if (std::filesystem::is_directory(path)) return SourceKind::TiffFolder;
    if (endsWithLower(path, ".vdb")) return SourceKind::Vdb;
    return SourceKind::Raw;
}

const char* sourceKindText(SourceKind kind)
{
    switch (kind) {
        case SourceKind::Nrrd:
            return "a NRRD file";
        case SourceKind::Nifti:
            return "a NIfTI file";
        case SourceKind::Tiff:
            return "a TIFF file";
        case SourceKind::TiffFolder:
            return "a folder of TIFF slices";
        case SourceKind::Vdb:
            return "an OpenVDB file";
        case SourceKind::Raw:
            break;
    }
    return "a raw file";
}

namespace {
/// A brick store is a folder holding this manifest (store/store_layout.h names it too; the store
/// tests open a written store here and expect the refusal below).
constexpr const char* kStoreManifest = "manifest.json";
}  // namespace

bool choosesVolumes(SourceKind kind)
{
    return kind == SourceKind::Tiff || kind == SourceKind::TiffFolder ||
           kind == SourceKind::Nifti || kind == SourceKind::Nrrd;
}

std::unique_ptr<SliceSource> openSourceFile(const std::string& path, const std::string& grid,
                                            const VolumeChoice& planes)
{
    if (std::filesystem::is_directory(path) &&
        std::filesystem::exists(std::filesystem::path(path) / kStoreManifest))
        throw ValueError(path +
                         ": is a brick store, not a volume (convert reads raw, NRRD, NIfTI, "
                         "TIFF and OpenVDB files; info describes a store)");
    const SourceKind kind = sourceKind(path);
    if (planes.any() && !choosesVolumes(kind))
        throw ValueError(path + ": is " + sourceKindText(kind) +
                         "; series, channels and frames are chosen in TIFF, NIfTI and NRRD "
                         "files only");
    switch (kind) {
        case SourceKind::Nrrd:
            return openNrrdSource(path, planes);
        case SourceKind::Nifti:
            return openNiftiSource(path, planes);
        case SourceKind::Tiff:
        case SourceKind::TiffFolder:
            return openTiffSource(path, planes);
        case SourceKind::Vdb:
            if (grid.empty()) throw ValueError(path + ": an OpenVDB source needs the name of the grid to read");
            return openVdbSource(path, grid);
        case SourceKind::Raw:
            break;
    }
    return nullptr;
}

std::unique_ptr<SliceSource> openGeneratorSource(const std::string& spec)
{
    // name[:size][:type], size = N or NxMxK
    std::vector<std::string> parts;
    for (std::size_t start = 0;;) {
        std::size_t c = spec.find(':', start);
        parts.push_back(spec.substr(start, c == std::string::npos ? std::string::npos : c - start));
        if (c == std::string::npos) break;
        start = c + 1;
    }
    auto gen = makeGenerator(parts[0]);
    Dims dims = gen->defaultDims();
    ValueType type = ValueType::F32;
    for (std::size_t p = 1; p < parts.size(); ++p) {
        const std::string& s = parts[p];
        if (s == "u8" || s == "u16" || s == "f32") {
            type = parseValueType(s);
            continue;
        }
        std::size_t d[3] = {0, 0, 0};
        int n = 0;
        std::size_t pos = 0;
        try {
            while (n < 3 && pos <= s.size()) {
                std::size_t x = s.find('x', pos);
                std::string num = s.substr(pos, x == std::string::npos ? std::string::npos : x - pos);
                if (num.empty() || num.find_first_not_of("0123456789") != std::string::npos) throw std::invalid_argument(num);
                d[n++] = std::stoull(num);
                if (x == std::string::npos) break;
                pos = x + 1;
            }
        } catch (const std::exception&) {
            n = 0;
        }
        if (n == 1) dims = {d[0], d[0], d[0]};
        else if (n == 3) dims = {d[0], d[1], d[2]};
        else
            throw OptionError("generate", spec + ": expected NAME[:N or :NxMxK][:u8|u16|f32], got '" + s + "'");
    }
    return std::make_unique<GeneratorSource>(std::move(gen), dims, type);
}

std::unique_ptr<SliceSource> openRawSource(const RawSpec& spec)
{
    return std::make_unique<RawSource>(spec);
}

std::unique_ptr<SliceSource> volumeSource(const Volume& volume)
{
    return std::make_unique<InCoreSource>(volume);
}

Volume readWholeSource(SliceSource& source)
{
    Dims d = source.dims();
    Volume v(d, source.type(), source.spacing());
    std::vector<float> slice(d.x * d.y);
    for (std::size_t z = 0; z < d.z; ++z) {
        source.readSlab(z, 1, slice.data());
        for (std::size_t i = 0; i < slice.size(); ++i) v.set(z * slice.size() + i, slice[i]);
    }
    v.setDescription(source.description());
    return v;
}

}  // namespace brickcast
