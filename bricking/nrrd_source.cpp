// SPDX-License-Identifier: MIT
// NRRD via Teem: the header is parsed by nrrdLoad with skipData, which leaves a single data file
// open at the first voxel; raw and gzip encodings are then streamed slab by slab. Data split over
// several detached files ("data file: FORMAT MIN MAX STEP" or "LIST") are streamed one file after
// the other, each with the header's line and byte skips.
#include "bricking/source_common.h"
#include "bricking/slice_source.h"

#include "core/error.h"

#include <teem/nrrd.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <regex>

namespace brickcast {

namespace {

using detail::SampleType;

constexpr const char* kGzipSkipFromEnd =
    ": a byte skip of -1 (data at the end of the file) needs the raw encoding, not gzip";

class NrrdSource final : public SliceSource {
public:
    explicit NrrdSource(const std::string& path) : mPath(path)
    {
        checkHeaderText();
        Nrrd* nrrd = nrrdNew();
        NrrdIoState* nio = nrrdIoStateNew();
        nio->skipData = 1;
        nio->keepNrrdDataFileOpen = 1;
        if (nrrdLoad(nrrd, path.c_str(), nio)) {
            char* err = biffGetDone(NRRD);
            std::string msg = err ? err : "unknown error";
            free(err);
            while (!msg.empty() && (msg.back() == '\n' || msg.back() == ' ')) msg.pop_back();
            for (auto& c : msg)
                if (c == '\n') c = ' ';
            nrrdIoStateNix(nio);
            nrrdNix(nrrd);
            throw FormatError(path + ": not a readable NRRD (" + msg + ")");
        }
        try {
            parse(nrrd, nio);
        } catch (...) {
            if (nio->dataFile) std::fclose(nio->dataFile);
            nrrdIoStateNix(nio);
            nrrdNix(nrrd);
            throw;
        }
        std::FILE* data = nio->dataFile;
        nio->dataFile = nullptr;
        mSwap = mSize > 1 && nio->endian != airEndianUnknown && nio->endian != airMyEndian();
        nrrdIoStateNix(nio);
        nrrdNix(nrrd);
        const std::uint64_t sliceBytes = std::uint64_t(mDims.x) * mDims.y * mSize;
        if (!mParts.empty()) {
            if (data) std::fclose(data);
            return;  // each part is opened as the slabs reach it
        }
        if (!data) throw IoError(path + ": the NRRD data file could not be opened");
        mStream = std::make_unique<detail::VoxelStream>(
            data, mGzip, path, detail::VoxelStream::Layout{sliceBytes * mDims.z, sliceBytes, 0});
        // Teem skips the bytes of raw data; those of compressed data lie in the decompressed
        // stream.
        if (mGzip && mByteSkip > 0) mStream->skip(std::uint64_t(mByteSkip));
    }

    Dims dims() const override { return mDims; }
    ValueType type() const override { return detail::storeType(mType); }
    std::array<double, 3> spacing() const override { return mSpacing; }
    Orientation orientation() const override { return mOrientation; }
    std::string description() const override { return "nrrd " + mPath; }
    ConversionLoss loss() const override { return mLoss; }

    void readSlab(std::size_t, std::size_t count, float* out) override
    {
        const std::size_t n = mDims.x * mDims.y * count;
        mBuf.resize(n * mSize);
        for (std::size_t done = 0; done < mBuf.size();) {
            if (!mParts.empty() && (!mStream || mStream->consumed() == mPartBytes))
                openPart(mNextPart++);
            const std::size_t take = std::size_t(std::min<std::uint64_t>(
                mBuf.size() - done,
                mParts.empty() ? mBuf.size() : mPartBytes - mStream->consumed()));
            mStream->read(mBuf.data() + done, take);
            done += take;
        }
        detail::toFloat(mType, mSwap, mBuf.data(), n, out, mLoss);
    }

private:
    void parse(Nrrd* nrrd, NrrdIoState* nio)
    {
        if (nio->encoding != nrrdEncodingRaw && nio->encoding != nrrdEncodingGzip)
            throw FormatError(mPath + ": unsupported NRRD encoding '" + std::string(nio->encoding->name) +
                              "' (expected raw or gzip)");
        mGzip = nio->encoding == nrrdEncodingGzip;
        mByteSkip = nio->byteSkip;
        if (mGzip && mByteSkip < 0 && !nio->dataFSkip) throw FormatError(mPath + kGzipSkipFromEnd);
        switch (nrrd->type) {
        case nrrdTypeUChar: mType = SampleType::U8; break;
        case nrrdTypeChar: mType = SampleType::I8; break;
        case nrrdTypeUShort: mType = SampleType::U16; break;
        case nrrdTypeShort: mType = SampleType::I16; break;
        case nrrdTypeUInt: mType = SampleType::U32; break;
        case nrrdTypeInt: mType = SampleType::I32; break;
        case nrrdTypeFloat: mType = SampleType::F32; break;
        case nrrdTypeDouble: mType = SampleType::F64; break;
        default:
            throw FormatError(mPath + ": unsupported NRRD type '" + std::string(airEnumStr(nrrdType, nrrd->type)) +
                              "' (expected an 8/16/32-bit integer, float or double)");
        }
        mSize = detail::sampleSize(mType);
        if (nrrd->dim != 3)
            throw FormatError(mPath + ": expected a 3D NRRD, got dimension " + std::to_string(nrrd->dim));
        mDims = {nrrd->axis[0].size, nrrd->axis[1].size, nrrd->axis[2].size};
        const std::uint64_t bytes = checkedVoxelCount(mDims, mSize, mPath) * mSize;
        listParts(nio, bytes);
        for (int a = 0; a < 3; ++a) {
            const NrrdAxisInfo& ax = nrrd->axis[a];
            if (nrrd->spaceDim == 3) {
                double len = std::sqrt(ax.spaceDirection[0] * ax.spaceDirection[0] + ax.spaceDirection[1] * ax.spaceDirection[1] +
                                       ax.spaceDirection[2] * ax.spaceDirection[2]);
                if (len > 0 && std::isfinite(len)) {
                    mSpacing[a] = len;
                    for (int r = 0; r < 3; ++r) mOrientation.axes[std::size_t(r * 3 + a)] = ax.spaceDirection[r] / len;
                }
                if (a == 0)
                    for (int r = 0; r < 3; ++r)
                        if (std::isfinite(nrrd->spaceOrigin[r])) mOrientation.origin[std::size_t(r)] = nrrd->spaceOrigin[r];
            } else if (std::isfinite(ax.spacing) && ax.spacing > 0) {
                mSpacing[a] = ax.spacing;
            }
        }
        // The store's frame is NIfTI's, RAS (+x toward the patient's right, +y anterior, +z
        // superior): directions and an origin given in LPS (DICOM's) or LAS flip the world axes
        // that differ. Other spaces (scanner-xyz, 3D-right-handed, ...) name no anatomical frame
        // and are kept as they are.
        bool flip[3] = {false, false, false};
        switch (nrrd->spaceDim == 3 ? nrrd->space
                                    : nrrdSpaceUnknown) {  // only directions read above
            case nrrdSpaceLeftPosteriorSuperior:
            case nrrdSpaceLeftPosteriorSuperiorTime:
                flip[0] = flip[1] = true;
                break;
            case nrrdSpaceLeftAnteriorSuperior:
            case nrrdSpaceLeftAnteriorSuperiorTime:
                flip[0] = true;
                break;
            default:
                break;
        }
        for (int r = 0; r < 3; ++r) {
            if (!flip[r]) continue;
            mOrientation.origin[std::size_t(r)] = -mOrientation.origin[std::size_t(r)];
            for (int c = 0; c < 3; ++c)
                mOrientation.axes[std::size_t(r * 3 + c)] =
                    -mOrientation.axes[std::size_t(r * 3 + c)];
        }
    }

    /// Screens the header text for what Teem (1.12) mishandles rather than refuses, found by the
    /// NRRD fuzzer: a NUL byte in a header line makes its error message read past the line, and
    /// a "data file: FORMAT MIN MAX STEP" name is filled by handing FORMAT to sprintf with one
    /// int into a buffer 10 bytes longer than FORMAT, so any other conversion (%s, %n, a second
    /// %d) reads or writes memory it was never given, and a width beyond 9 (%63d) writes past
    /// the buffer. The header ends at its first empty line (attached data follow).
    void checkHeaderText() const
    {
        std::ifstream in(mPath, std::ios::binary);
        std::string line;
        for (int n = 1; n <= 1 << 16 && std::getline(in, line) && !line.empty(); ++n) {
            if (line.find('\0') != std::string::npos)
                throw FormatError(mPath + ": not a readable NRRD (header line " +
                                  std::to_string(n) + " holds a NUL byte)");
            static const std::regex field("data ?file: +(\\S+)( +\\S+){3,}.*");
            std::smatch m;
            if (!std::regex_match(line, m, field) || m[1].str().find('%') == std::string::npos)
                continue;
            if (!std::regex_match(m[1].str(), std::regex("[^%]*%0?[1-9]?d[^%]*")))
                throw FormatError(mPath + ": data file format '" + m[1].str() +
                                  "' must hold exactly one %d conversion, of width at most 9 "
                                  "(e.g. slice%03d.raw)");
        }
    }

    /// The detached data files of a header that splits its data over several (none for one
    /// file, which Teem opens): their paths (relative ones from the header's folder) and byte
    /// skips. Teem has checked that they exist and that their number divides the volume.
    void listParts(const NrrdIoState* nio, std::uint64_t bytes)
    {
        std::vector<std::string> names;
        if (nio->dataFNFormat) {
            const std::string format = nio->dataFNFormat;  // checked by checkHeaderText
            const long step = nio->dataFNStep;
            const long count = step != 0 ? (long(nio->dataFNMax) - nio->dataFNMin) / step + 1 : 0;
            if (count < 1)
                throw FormatError(mPath + ": data file numbers " + std::to_string(nio->dataFNMin) +
                                  " to " + std::to_string(nio->dataFNMax) + " by " +
                                  std::to_string(step) + " name no file");
            if (count == 1) return;
            for (long i = 0; i < count; ++i) {
                std::vector<char> name(format.size() + 32);
                std::snprintf(name.data(), name.size(), format.c_str(),
                              int(nio->dataFNMin + i * step));
                names.emplace_back(name.data());
            }
        } else {
            if (!nio->dataFNArr || nio->dataFNArr->len <= 1) return;
            for (unsigned i = 0; i < nio->dataFNArr->len; ++i) names.emplace_back(nio->dataFN[i]);
        }
        if (bytes % names.size() != 0)
            throw FormatError(mPath + ": " + std::to_string(names.size()) +
                              " data files do not divide the " + std::to_string(bytes) +
                              " bytes of the volume evenly");
        mPartBytes = bytes / names.size();
        const std::string folder = nio->path ? nio->path : "";
        for (std::size_t i = 0; i < names.size(); ++i) {
            Part part;
            part.path =
                names[i].front() == '/' || folder.empty() ? names[i] : folder + "/" + names[i];
            part.byteSkip = nio->dataFSkip ? nio->dataFSkip[i] : nio->byteSkip;
            part.lineSkip = nio->lineSkip;
            if (mGzip && part.byteSkip < 0) throw FormatError(mPath + kGzipSkipFromEnd);
            mParts.push_back(std::move(part));
        }
    }

    /// Opens detached part @p i at its first voxel: its line skip, then its byte skip (in the
    /// decompressed stream for gzip; -1 puts the data at the end of the file).
    void openPart(std::size_t i)
    {
        const Part& part = mParts.at(i);
        const std::string name = part.path + " (data file " + std::to_string(i + 1) + " of " +
                                 std::to_string(mParts.size()) + " of " + mPath + ")";
        std::FILE* f = std::fopen(part.path.c_str(), "rb");
        if (!f) throw IoError(name + ": cannot open: " + std::strerror(errno));
        for (unsigned line = 0; line < part.lineSkip;) {
            const int c = std::fgetc(f);
            if (c == EOF) {
                std::fclose(f);
                throw FormatError(name + ": the file ends within the " +
                                  std::to_string(part.lineSkip) + " lines to skip");
            }
            if (c == '\n') ++line;
        }
        const std::uint64_t sliceBytes = std::uint64_t(mDims.x) * mDims.y * mSize;
        if (!mGzip && part.byteSkip != 0 &&
            (part.byteSkip < 0 ? fseeko(f, -off_t(mPartBytes), SEEK_END)
                               : fseeko(f, off_t(part.byteSkip), SEEK_CUR)) != 0) {
            std::fclose(f);
            throw FormatError(name + ": cannot skip to its data (the file holds fewer than the " +
                              std::to_string(mPartBytes) + " bytes expected)");
        }
        mStream.reset();
        mStream = std::make_unique<detail::VoxelStream>(
            f, mGzip, name, detail::VoxelStream::Layout{mPartBytes, sliceBytes, i * mPartBytes});
        if (mGzip && part.byteSkip > 0) mStream->skip(std::uint64_t(part.byteSkip));
    }

    struct Part {
        std::string path;
        long byteSkip = 0;
        unsigned lineSkip = 0;
    };

    std::string mPath;
    Dims mDims;
    SampleType mType = SampleType::U8;
    std::size_t mSize = 1;
    bool mSwap = false;
    bool mGzip = false;
    long mByteSkip = 0;
    std::vector<Part> mParts;  ///< detached data files, when there are several
    std::uint64_t mPartBytes = 0;
    std::size_t mNextPart = 0;
    ConversionLoss mLoss;
    std::array<double, 3> mSpacing{1, 1, 1};
    Orientation mOrientation;
    std::unique_ptr<detail::VoxelStream> mStream;
    std::vector<std::uint8_t> mBuf;
};

}  // namespace

std::unique_ptr<SliceSource> openNrrdSource(const std::string& path)
{
    return std::make_unique<NrrdSource>(path);
}

}  // namespace brickcast
