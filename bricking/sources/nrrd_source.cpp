// SPDX-License-Identifier: MIT
// NRRD via Teem: the header is parsed by nrrdLoad with skipData, which leaves a single data file
// open at the first voxel; raw and gzip encodings are then streamed slab by slab. Data split over
// several detached files ("data file: FORMAT MIN MAX STEP" or "LIST") are streamed one file after
// the other, each with the header's line and byte skips. Of a NRRD of more than three axes
// (vector, colour, list or time axes besides the three of space), the one volume chosen is read
// in one pass: its samples lie in the data at increasing offsets, so each row is read where it
// lies (every component's samples of a voxel with it, where they are interleaved) and the rest
// stepped over.
#include "sources/source_common.h"
#include "sources/slice_source.h"

#include "core/error.h"

#include <teem/nrrd.h>

#include <cerrno>
#include <climits>
#include <cstdlib>
#include <cmath>
#include <cstring>
#include <algorithm>
#include <cctype>
#include <filesystem>
#include <fstream>

namespace brickcast {

namespace {

using detail::SampleType;

/// The most header lines read (a list of data files may name one file a slice).
constexpr std::size_t kMaxHeaderLines = std::size_t(1) << 20;

constexpr const char* kGzipSkipFromEnd =
    ": a negative byte skip (data placed from the end of the file) is read here for raw data "
    "only, not gzip, whose decompressed length is known only at its end";

/// What an axis of a NRRD of more than three is: one of the volume's, a component (vector,
/// colour, list, ...) or a time axis (time, or a domain outside space).
enum class AxisRole { Space, Component, Time };

class NrrdSource final : public SliceSource {
public:
    NrrdSource(const std::string& path, const VolumeChoice& choice) : mPath(path), mChoice(choice)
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
        if (!mParts.empty()) {
            if (data) std::fclose(data);
            return;  // each part is opened as the slabs reach it
        }
        if (!data) throw IoError(path + ": the NRRD data file could not be opened");
        // Teem skips the bytes of raw data; those of compressed data lie in the decompressed
        // stream.
        startStream(data, path + mChosen, 0, mDataBytes, mGzip ? mByteSkip : 0, mVolumeStart);
    }

    Dims dims() const override { return mDims; }
    ValueType type() const override { return detail::storeType(mType); }
    std::array<double, 3> spacing() const override { return mSpacing; }
    Orientation orientation() const override { return mOrientation; }
    std::string description() const override { return "nrrd " + mPath + mChosen; }
    ConversionLoss loss() const override { return mLoss; }
    std::vector<SourceWarning> warnings() const override { return mWarnings; }

    /// Rows are read where they lie in one plain data file whose samples are exact floats (a
    /// band's apron rows are read twice, so no loss may be counted twice): where the volume's
    /// voxels lie together, a slice's rows at once, else each row gathered as readSlab does.
    bool readsRows() const override
    {
        return mParts.empty() && mStream && mStream->seekable() && detail::exactInFloat(mType);
    }
    void readRows(std::size_t z0, std::size_t count, std::size_t y0, std::size_t y1,
                  float* out) override
    {
        if (contiguous()) {
            detail::readRowsAt(*mStream, mType, mSwap, mDims, z0, count, y0, y1, mBuf, out, mLoss);
            return;
        }
        const std::size_t nx = mDims.x;
        mBuf.resize(nx * mSize);
        for (std::size_t k = 0; k < count; ++k)
            for (std::size_t y = y0; y < y1; ++y) {
                // The stream starts at the volume's first voxel.
                gatherRow(offsetOf(y, z0 + k), mBuf.data(),
                          [this](std::uint64_t at, std::uint8_t* to, std::size_t n) {
                              mStream->readAt(at - mVolumeStart, to, n);
                          });
                detail::toFloat(mType, mSwap, mBuf.data(), nx,
                                out + (k * (y1 - y0) + (y - y0)) * nx, mLoss);
            }
    }

    void readSlab(std::size_t z0, std::size_t count, float* out) override
    {
        const std::size_t nx = mDims.x, ny = mDims.y, n = nx * ny * count;
        mBuf.resize(n * mSize);
        if (contiguous()) {
            moveTo(offsetOf(0, z0));
            readBytes(mBuf.data(), mBuf.size());
        } else {
            for (std::size_t k = 0; k < count; ++k)
                for (std::size_t y = 0; y < ny; ++y)
                    readRow(offsetOf(y, z0 + k), mBuf.data() + (k * ny + y) * nx * mSize);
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
        mByteSkip = nio->dataFSkip ? nio->dataFSkip[0] : nio->byteSkip;  // per file (SKIPLIST)
        if (mGzip && mByteSkip < 0) throw FormatError(mPath + kGzipSkipFromEnd);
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
        if (nrrd->dim < 3)
            throw FormatError(mPath +
                              ": expected a volume (3 axes of space, and perhaps vector "
                              "or time axes), got dimension " +
                              std::to_string(nrrd->dim));
        pickVolume(nrrd);
        mDims = {nrrd->axis[mAxes[0]].size, nrrd->axis[mAxes[1]].size, nrrd->axis[mAxes[2]].size};
        checkedVoxelCount(mDims, mSize, mPath);
        listParts(nio, mDataBytes);
        std::array<bool, 3> directed{true, true, true};
        for (int a = 0; a < 3; ++a) {
            const unsigned axis = mAxes[std::size_t(a)];  // the NRRD's axis
            const NrrdAxisInfo& ax = nrrd->axis[axis];
            if (directions(nrrd)) {
                double len = std::sqrt(ax.spaceDirection[0] * ax.spaceDirection[0] + ax.spaceDirection[1] * ax.spaceDirection[1] +
                                       ax.spaceDirection[2] * ax.spaceDirection[2]);
                if (len > 0 && std::isfinite(len)) {
                    mSpacing[a] = len;
                    for (int r = 0; r < 3; ++r) mOrientation.axes[std::size_t(r * 3 + a)] = ax.spaceDirection[r] / len;
                } else {
                    // "none" (NaN) marks an axis outside the space, which a volume's three axes
                    // are not; (0,0,0) has no direction.
                    const std::string given = std::isnan(len)
                                                  ? std::string("none")
                                                  : "(" + numberText(ax.spaceDirection[0]) + "," +
                                                        numberText(ax.spaceDirection[1]) + "," +
                                                        numberText(ax.spaceDirection[2]) + ")";
                    mWarnings.push_back({mPath + ": the space direction of axis " +
                                         std::to_string(axis) + " is " + given +
                                         " (expected a vector of positive length); the axis is "
                                         "made perpendicular to the others, with spacing 1"});
                    directed[std::size_t(a)] = false;
                }
                if (a == 0)
                    for (int r = 0; r < 3; ++r)
                        if (std::isfinite(nrrd->spaceOrigin[r])) mOrientation.origin[std::size_t(r)] = nrrd->spaceOrigin[r];
            } else {
                // The step between samples: the spacing (Teem refuses 0 and Inf), or, where
                // there is none, the axis min and max, as Teem computes it. A negative step runs
                // the axis backwards (positions fall as the index grows).
                const bool node = ax.center == nrrdCenterNode;
                double step = ax.spacing;
                if (!std::isfinite(step) && std::isfinite(ax.min) && std::isfinite(ax.max))
                    step = (ax.max - ax.min) /
                           double(node ? std::max<std::size_t>(1, ax.size - 1) : ax.size);
                if (std::isfinite(step) && step != 0) {
                    mSpacing[a] = std::fabs(step);
                    if (step < 0) mOrientation.axes[std::size_t(a * 3 + a)] = -1;
                }
                // An axis min places the axis: it is the first sample's position for node
                // centering, and the edge of its cell, half a step before it, for cell centering
                // (Teem's default where none is given).
                if (std::isfinite(ax.min))
                    mOrientation.origin[std::size_t(a)] =
                        ax.min + (!node && std::isfinite(step) ? step / 2 : 0);
            }
        }
        // The store's frame is NIfTI's, RAS (+x toward the patient's right, +y anterior, +z
        // superior): directions and an origin given in LPS (DICOM's) or LAS flip the world axes
        // that differ. Other spaces (scanner-xyz, 3D-right-handed, ...) name no anatomical frame
        // and are kept as they are.
        bool flip[3] = {false, false, false};
        switch (directions(nrrd) ? nrrd->space : nrrdSpaceUnknown) {  // only directions read above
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
        // In RAS: a cross product taken in LAS, a left-handed frame, would point the other way.
        detail::completeAxes(mOrientation.axes, directed);
    }

    /// Whether the space directions place the axes in 3D: a space of 3 dimensions, or of 4 (an
    /// anatomical or scanner space with time, or a space dimension of 4 as ITK writes for 4D
    /// images), whose fourth component is time's.
    static bool directions(const Nrrd* nrrd) { return nrrd->spaceDim == 3 || nrrd->spaceDim == 4; }

    /// The role of NRRD axis @p i of a file of more than three: with space directions, the axes
    /// that have one in space are the volume's (one in time only, of a space of 4 dimensions, is
    /// a time axis); without, those of kind domain or space, or of no kind. Of the others, time
    /// and domain axes are time axes, every other kind (vector, list, colour, tensor, ...), or
    /// none, holds components. @throw FormatError where a direction and a kind disagree (a vector
    /// axis with a direction in space, a space axis without one).
    AxisRole roleOf(const Nrrd* nrrd, unsigned i, bool byDirection) const
    {
        const NrrdAxisInfo& ax = nrrd->axis[i];
        const int kind = ax.kind;
        const AxisRole byKind =
            kind == nrrdKindUnknown || kind == nrrdKindDomain || kind == nrrdKindSpace
                ? AxisRole::Space
            : kind == nrrdKindTime ? AxisRole::Time
                                   : AxisRole::Component;
        if (!byDirection) return byKind;
        const double* d = ax.spaceDirection;
        if (std::isnan(d[0])) {
            if (kind == nrrdKindSpace)
                throw FormatError(mPath + ": " + axisText(nrrd, i) +
                                  " has no space direction (none), yet its kind is space");
            return kind == nrrdKindDomain || kind == nrrdKindTime ? AxisRole::Time
                                                                  : AxisRole::Component;
        }
        const bool inTime = nrrd->spaceDim == 4 && d[0] == 0 && d[1] == 0 && d[2] == 0;
        const AxisRole role = inTime ? AxisRole::Time : AxisRole::Space;
        const bool agree = kind == nrrdKindUnknown || kind == nrrdKindDomain || byKind == role;
        if (!agree)
            throw FormatError(mPath + ": " + axisText(nrrd, i) + " has a space direction " +
                              (inTime ? "in time" : "in space") + ", yet its kind says " +
                              (byKind == AxisRole::Component ? "it holds components"
                               : byKind == AxisRole::Time    ? "it is of time"
                                                             : "it is of space") +
                              " (the header contradicts itself)");
        return role;
    }

    /// "axis 0 (size 3, kind vector)", for messages.
    static std::string axisText(const Nrrd* nrrd, unsigned i)
    {
        const int kind = nrrd->axis[i].kind;
        return "axis " + std::to_string(i) + " (size " + std::to_string(nrrd->axis[i].size) + ", " +
               (kind == nrrdKindUnknown ? std::string("no kind")
                                        : "kind " + std::string(airEnumStr(nrrdKind, kind))) +
               ")";
    }

    /// Which of the NRRD's axes are the volume's x, y and z, and where in the data the volume
    /// the choice names starts: a 3D NRRD is its volume; of more axes, three are of space (in
    /// their order), and at most one other of more than one sample holds components (chosen
    /// with --channel) and one is a time axis (--frame). Also the bytes of all the data.
    /// @throw FormatError naming the axes where they cannot be told apart, or the choice is
    /// missing or beyond them.
    void pickVolume(const Nrrd* nrrd)
    {
        const unsigned dim = nrrd->dim;
        std::vector<std::uint64_t> stride(dim);  // in samples
        std::uint64_t samples = 1;
        for (unsigned i = 0; i < dim; ++i) {
            stride[i] = samples;
            std::uint64_t bytes = 0;
            if (__builtin_mul_overflow(samples, std::uint64_t(nrrd->axis[i].size), &samples) ||
                __builtin_mul_overflow(samples, std::uint64_t(mSize), &bytes) ||
                bytes > (std::uint64_t(1) << 62))
                throw FormatError(mPath + ": sizes whose data overflow (more than 2^62 bytes)");
        }
        mDataBytes = samples * mSize;
        std::vector<unsigned> space, component, time;
        if (dim == 3) {
            space = {0, 1, 2};
        } else {
            bool byDirection = false;
            for (unsigned i = 0; i < dim && directions(nrrd); ++i)
                byDirection = byDirection || !std::isnan(nrrd->axis[i].spaceDirection[0]);
            for (unsigned i = 0; i < dim; ++i) {
                const AxisRole role = roleOf(nrrd, i, byDirection);
                (role == AxisRole::Space  ? space
                 : role == AxisRole::Time ? time
                                          : component)
                    .push_back(i);
            }
            // Axes of one sample are no choice: beyond three of space, the last are let go.
            for (std::size_t i = space.size(); i-- > 0 && space.size() > 3;)
                if (nrrd->axis[space[i]].size == 1) space.erase(space.begin() + std::ptrdiff_t(i));
            auto list = [&](const std::vector<unsigned>& axes) {
                std::string t;
                for (std::size_t i = 0; i < axes.size(); ++i)
                    t += (i ? i + 1 == axes.size() ? " and " : ", " : "") + axisText(nrrd, axes[i]);
                return t;
            };
            if (space.size() != 3) {
                const bool one = space.size() == 1;
                throw FormatError(
                    mPath + ": " + (space.empty() ? std::string("none") : list(space)) +
                    " of its " + std::to_string(dim) + " axes " +
                    (byDirection ? one ? "has a space direction" : "have a space direction"
                     : one       ? "is of kind domain or space, or of no kind"
                                 : "are of kind domain or space, or of no kind") +
                    "; a volume has three axes of space (" +
                    (byDirection ? "give the others the space direction none"
                                 : "give each axis its kind, e.g. kinds: vector domain domain "
                                   "domain") +
                    ")");
            }
            for (std::vector<unsigned>* axes : {&component, &time})
                axes->erase(std::remove_if(axes->begin(), axes->end(),
                                           [&](unsigned i) { return nrrd->axis[i].size == 1; }),
                            axes->end());
            if (component.size() > 1 || time.size() > 1)
                throw FormatError(
                    mPath + ": " + list(component.size() > 1 ? component : time) + " each hold " +
                    (component.size() > 1 ? "components (--channel)" : "time points (--frame)") +
                    "; a NRRD is read with at most one of each");
        }
        const std::uint64_t components = component.empty() ? 1 : nrrd->axis[component[0]].size;
        const std::uint64_t frames = time.empty() ? 1 : nrrd->axis[time[0]].size;
        const bool timeKind = time.empty() || nrrd->axis[time[0]].kind == nrrdKindTime;
        const std::vector<std::uint64_t> picked = detail::chooseVolume(
            mPath + ": the file",
            {{mChoice.series, 1, "series", "--series"},
             {mChoice.channel, components, "component", "--channel"},
             {mChoice.frame, frames, timeKind ? "time point" : "volume", "--frame"}},
            mChosen);
        if (!mChosen.empty()) mChosen += ")";
        mVolumeStart = 0;
        if (!component.empty()) mVolumeStart += picked[1] * stride[component[0]];
        if (!time.empty()) mVolumeStart += picked[2] * stride[time[0]];
        mVolumeStart *= mSize;
        for (std::size_t a = 0; a < 3; ++a) {
            mAxes[a] = space[a];
            mStride[a] = stride[space[a]];
        }
    }

    /// How a header line ended (None: at the end of the file).
    enum class LineEnd { None, Lf, CrLf, Cr };

    /// Screens the header text for what Teem (1.12) mishandles rather than refuses (found by the
    /// NRRD fuzzer and by review):
    /// - a NUL byte in a header line makes its error message read past the line, and so (in a
    ///   list of data files) does a last line the file ends without a line end; such a line is
    ///   dropped by Teem elsewhere, so it is refused wherever it is;
    /// - error messages are built in a 1025-byte buffer, and a field's message quotes its line,
    ///   so a malformed line of some 1000 characters (or a data file name that long with its
    ///   folder) overflows it: lines other than comments, key/value pairs and content are read to
    ///   512 characters, data file names with their folder to 900 (the field is what comes before
    ///   the first ": ", and a key/value pair has its ":=" before any ": ", as Teem splits them);
    /// - after "data file: LIST", Teem reads every line to the end as a file name, an empty one
    ///   too (whose name it reads past): those lines are checked to the end, and an empty one
    ///   refused;
    /// - a header of more than 2^20 lines is refused rather than read in part;
    /// - a "data file: FORMAT MIN MAX STEP" name is filled by handing FORMAT to sprintf with one
    ///   int into a buffer 10 bytes longer than FORMAT, so any other conversion (%s, %n, a second
    ///   %d) reads or writes memory it was never given, and a width beyond 9 (%63d) writes past
    ///   the buffer; Teem takes any line whose text holds % and d with digits between for such a
    ///   format, and sscanf reads "1+2+1" as its three numbers.
    /// Lines end as Teem ends them (LF, CR LF or CR); the header ends at its first empty line
    /// (attached data follow). A hand-written scan: std::regex's recursion overflows the stack on
    /// a line of some 20 KB.
    void checkHeaderText() const
    {
        if (mPath.size() > 900)  // Teem quotes it in its messages
            throw FormatError(mPath.substr(0, 60) + "...: a path of " +
                              std::to_string(mPath.size()) +
                              " characters; at most 900 are read (a shorter or relative path, or a "
                              "link, will do)");
        // This screen reads the header, and Teem then opens it again: a FIFO would block the
        // second open for ever.
        std::error_code ec;
        const auto status = std::filesystem::status(mPath, ec);
        if (!ec && std::filesystem::exists(status) && !std::filesystem::is_regular_file(status))
            throw FormatError(mPath +
                              ": a NRRD header must be a regular file (it is read twice); "
                              "save it to a file first");
        const std::size_t folder = std::filesystem::path(mPath).parent_path().string().size();
        std::ifstream in(mPath, std::ios::binary);
        std::string line;
        bool listed = false;  // after "data file: LIST", every line to the end is a file name
        LineEnd end = LineEnd::Lf, previous = LineEnd::Lf;
        for (std::size_t n = 1; nextLine(in, line, end); ++n, previous = end) {
            const std::string at =
                mPath + ": not a readable NRRD (header line " + std::to_string(n);
            // A data file's name, as Teem quotes it with the header's folder.
            const auto checkNameLength = [&] {
                if (folder + line.size() > 900)
                    throw FormatError(at + " names a data file of " +
                                      std::to_string(folder + line.size()) +
                                      " characters with its folder; at most 900 are read)");
            };
            if (line.empty() && !listed) {
                // The empty line that ends the header: after lines ended by a lone CR, its CR LF
                // may be a CR and the first data byte (Teem takes both as one line end).
                if (end == LineEnd::CrLf && previous == LineEnd::Cr)
                    throw FormatError(at +
                                      " ends the header with CR LF after lines ended by CR "
                                      "alone: whether the LF is the first data byte is not "
                                      "known; end every line the same way)");
                break;
            }
            if (n > kMaxHeaderLines)
                throw FormatError(at + ": the header runs past " + std::to_string(kMaxHeaderLines) +
                                  " lines)");
            if (line.find('\0') != std::string::npos) throw FormatError(at + " holds a NUL byte)");
            if (end == LineEnd::None)
                throw FormatError(at +
                                  " ends the file without a line end, and Teem would drop it;"
                                  " end the line with a newline)");
            if (listed) {
                if (line.empty())
                    throw FormatError(at +
                                      " is empty, in the list of data files, which runs to the "
                                      "end of the header)");
                checkNameLength();
                continue;
            }
            // Teem takes the field name from before the first ": " (in any case); a line is a
            // key/value pair only when ":=" comes before any ": ".
            const std::size_t colon = line.find(": ");
            std::string field = line.substr(0, std::min(colon, line.size()));
            std::transform(field.begin(), field.end(), field.begin(),
                           [](unsigned char c) { return char(std::tolower(c)); });
            const std::size_t assign = line.find(":=");
            const bool keyValue = assign != std::string::npos && assign < colon;
            const bool dataFile =
                colon != std::string::npos && (field == "data file" || field == "datafile");
            const bool free =
                line[0] == '#' || keyValue || (colon != std::string::npos && field == "content");
            if (!dataFile && !free && line.size() > 512)
                throw FormatError(at + " is " + std::to_string(line.size()) +
                                  " characters long; at most 512 are read)");
            if (!dataFile) continue;
            checkNameLength();
            const std::string info = line.substr(colon + 2);
            const std::vector<std::string> words = dataFileWords(info);
            // Teem takes "LIST" and "SKIPLIST" as prefixes ("LIST3": sub-dimension 3).
            listed = !words.empty() && (words[0].compare(0, 4, "LIST") == 0 ||
                                        words[0].compare(0, 8, "SKIPLIST") == 0);
            // Teem reads the line as "FORMAT MIN MAX STEP" whenever it holds a % conversion with
            // an int (%d, %03d), and sscanf takes "1+2+1" for the three numbers.
            if (!words.empty() && holdsIntConversion(info) && !singleIntConversion(words[0]))
                throw FormatError(mPath + ": data file format '" + words[0] +
                                  "' must hold exactly one %d conversion, of width at most 9 "
                                  "(e.g. slice%03d.raw)");
            if (!words.empty() && holdsIntConversion(info)) checkFormatRange(words);
        }
    }

    /// "FORMAT MIN MAX STEP": Teem counts from MIN to MAX in an int, so a MAX near 2^31 never
    /// ends its loop (and a zero step never moves). At most as many files as a list may name.
    void checkFormatRange(const std::vector<std::string>& words) const
    {
        if (words.size() < 4) return;  // Teem's own message names what is missing
        long long v[3];
        for (int i = 0; i < 3; ++i) {
            char* end = nullptr;
            errno = 0;
            v[i] = std::strtoll(words[std::size_t(i) + 1].c_str(), &end, 10);
            if (errno || *end) return;  // not numbers: Teem refuses the line itself
            if (v[i] < INT_MIN || v[i] > INT_MAX)
                throw FormatError(mPath + ": data file format '" + words[0] + "': " +
                                  words[std::size_t(i) + 1] + " is beyond the range of an int");
        }
        const long long min = v[0], max = v[1], step = v[2];
        const long long files = step == 0 || (max - min) / step < 0 ? -1 : (max - min) / step + 1;
        if (files < 1 || files > (long long)kMaxHeaderLines)
            throw FormatError(mPath + ": data file format '" + words[0] + " " + words[1] + " " +
                              words[2] + " " + words[3] + "' names " +
                              (files < 1
                                   ? std::string("no files (the step must lead from min to max)")
                                   : std::to_string(files) + " files; at most " +
                                         std::to_string(kMaxHeaderLines) + " are read"));
    }

    /// True when @p text holds a '%', digits and a 'd' (Teem's test for a file-name format).
    static bool holdsIntConversion(const std::string& text)
    {
        for (std::size_t i = text.find('%'); i != std::string::npos; i = text.find('%', i + 1)) {
            std::size_t j = i + 1;
            while (j < text.size() && std::isdigit(static_cast<unsigned char>(text[j]))) ++j;
            if (j < text.size() && text[j] == 'd') return true;
        }
        return false;
    }

    /// One line as Teem's airOneLine reads it (LF, CR LF or a lone CR ends it), without its end;
    /// false at the end of the file with nothing read. @p end tells which line end closed it.
    static bool nextLine(std::istream& in, std::string& line, LineEnd& end)
    {
        line.clear();
        for (int c; (c = in.get()) != EOF;) {
            end = LineEnd::Lf;
            if (c == '\n') return true;
            if (c == '\r') {
                end = in.peek() == '\n' ? LineEnd::CrLf : LineEnd::Cr;
                if (end == LineEnd::CrLf) in.get();
                return true;
            }
            line.push_back(char(c));
        }
        end = LineEnd::None;
        return !line.empty();
    }

    /// The words of a "data file:" line's text, split at spaces and tabs only, where Teem ends
    /// the format (a \v or \f stays inside a word, as it does inside Teem's format).
    static std::vector<std::string> dataFileWords(const std::string& info)
    {
        std::vector<std::string> words;
        std::string word;
        for (const char c : info + " ") {
            if (c == ' ' || c == '\t') {
                if (!word.empty()) words.push_back(word);
                word.clear();
            } else {
                word.push_back(c);
            }
        }
        return words;
    }

    /// True when @p format holds exactly one conversion, %d with an optional 0 flag and a width
    /// of at most one digit; %% stands for a '%'.
    static bool singleIntConversion(const std::string& format)
    {
        int conversions = 0;
        for (std::size_t i = 0; i < format.size(); ++i) {
            if (format[i] != '%') continue;
            if (i + 1 < format.size() && format[i + 1] == '%') {
                ++i;
                continue;
            }
            std::size_t j = i + 1;
            if (j < format.size() && format[j] == '0') ++j;
            if (j < format.size() && format[j] >= '1' && format[j] <= '9') ++j;
            if (j >= format.size() || format[j] != 'd') return false;
            ++conversions;
            i = j;
        }
        return conversions == 1;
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
        mLineSkip = nio->lineSkip;
        const std::string folder = nio->path ? nio->path : "";
        for (std::size_t i = 0; i < names.size(); ++i) {
            Part part;
            part.path = (!names[i].empty() && names[i].front() == '/') || folder.empty()
                            ? names[i]
                            : folder + "/" + names[i];
            part.byteSkip = nio->dataFSkip ? nio->dataFSkip[i] : nio->byteSkip;
            if (mGzip && part.byteSkip < 0) throw FormatError(mPath + kGzipSkipFromEnd);
            mParts.push_back(std::move(part));
        }
    }

    /// Opens detached part @p i at data byte @p from (in it): its line skip, then its byte skip
    /// (in the decompressed stream for gzip; -1-N puts the data N bytes before the end of the
    /// file), then the bytes before @p from.
    void openPart(std::size_t i, std::uint64_t from)
    {
        const Part& part = mParts.at(i);
        const std::string name =
            part.path + " (data file " + std::to_string(i + 1) + " of " +
            std::to_string(mParts.size()) + " of " + mPath +
            (mChosen.empty() ? "" : ", " + mChosen.substr(2, mChosen.size() - 3)) + ")";
        std::FILE* f = std::fopen(part.path.c_str(), "rb");
        if (!f) throw IoError(name + ": cannot open: " + std::strerror(errno));
        for (unsigned line = 0; line < mLineSkip;) {  // lines end as in Teem: LF, CR LF, CR
            const int c = std::fgetc(f);
            if (c == EOF) {
                std::fclose(f);
                throw FormatError(name + ": the file ends within the " + std::to_string(mLineSkip) +
                                  " lines to skip");
            }
            if (c == '\r') {
                const int next = std::fgetc(f);
                if (next != '\n' && next != EOF) std::ungetc(next, f);
            }
            if (c == '\n' || c == '\r') ++line;
        }
        // As in Teem, a skip of -1-N puts the data N bytes before the end of the file.
        const off_t trailing = part.byteSkip < 0 ? off_t(-(part.byteSkip + 1)) : 0;
        if (!mGzip && part.byteSkip != 0 &&
            (part.byteSkip < 0 ? fseeko(f, -(off_t(mPartBytes) + trailing), SEEK_END)
                               : fseeko(f, off_t(part.byteSkip), SEEK_CUR)) != 0) {
            std::fclose(f);
            throw FormatError(name + ": cannot skip to its data (the file holds fewer than the " +
                              std::to_string(mPartBytes) + " bytes expected)");
        }
        mStream.reset();
        startStream(f, name, i * mPartBytes, mPartBytes, mGzip ? part.byteSkip : 0, from);
    }

    /// Reads data from @p file, which holds @p bytes of them from data byte @p first on, starting
    /// at data byte @p from: after @p gzipSkip bytes of its decompressed stream, and the data
    /// before @p from (sought past in a plain file, decompressed and dropped in gzip).
    void startStream(std::FILE* file, const std::string& name, std::uint64_t first,
                     std::uint64_t bytes, long gzipSkip, std::uint64_t from)
    {
        const std::uint64_t lead = from - first;
        // Where the data end, the first slice of the volume they do not hold is told: its
        // slices lie mStride[2] samples apart from its first voxel on, each spanning from its
        // first voxel to its last. The bytes expected of the file are those up to the volume's
        // last voxel.
        const std::uint64_t needed = std::min(first + bytes, volumeEnd()) - from;
        mStream = std::make_unique<detail::VoxelStream>(
            file, mGzip, name,
            detail::VoxelStream::Layout{needed, mStride[2] * mSize, from - mVolumeStart,
                                        sliceSpan()});
        if (gzipSkip > 0) mStream->skip(std::uint64_t(gzipSkip));
        if (lead > 0) mStream->skip(lead);  // the data before @p from
        mPos = from;
        mStreamEnd = first + bytes;
    }

    /// The bytes from a slice's first voxel to the end of its last.
    std::uint64_t sliceSpan() const
    {
        return (std::uint64_t(mDims.y - 1) * mStride[1] + std::uint64_t(mDims.x - 1) * mStride[0] +
                1) *
               mSize;
    }

    /// The data byte after the volume's last voxel.
    std::uint64_t volumeEnd() const { return offsetOf(0, mDims.z - 1) + sliceSpan(); }

    /// Whether the volume's voxels lie together in the data (x, y and z its first three axes).
    bool contiguous() const
    {
        return mStride[0] == 1 && mStride[1] == mDims.x && mStride[2] == mDims.x * mDims.y;
    }

    /// The data byte of voxel (0, y, z).
    std::uint64_t offsetOf(std::size_t y, std::size_t z) const
    {
        return mVolumeStart +
               (std::uint64_t(y) * mStride[1] + std::uint64_t(z) * mStride[2]) * mSize;
    }

    /// Moves on to data byte @p target (never back: the volume's voxels lie at increasing
    /// offsets, and slabs come in increasing z), into the part that holds it.
    void moveTo(std::uint64_t target)
    {
        if (target < mPos) throw InvariantError(mPath + ": a read before the data already read");
        if (!mParts.empty() && (!mStream || target >= mStreamEnd)) {
            openPart(std::size_t(target / mPartBytes), target);
            return;
        }
        mStream->pass(target - mPos);
        mPos = target;
    }

    /// The next @p n data bytes, from as many parts as hold them.
    void readBytes(std::uint8_t* out, std::size_t n)
    {
        while (n > 0) {
            if (!mParts.empty() && (!mStream || mPos == mStreamEnd))
                openPart(std::size_t(mPos / mPartBytes), mPos);
            const std::size_t take = std::size_t(std::min<std::uint64_t>(n, mStreamEnd - mPos));
            if (take == 0) throw InvariantError(mPath + ": a read beyond the data");
            mStream->read(out, take);
            mPos += take;
            out += take;
            n -= take;
        }
    }

    /// The row of x samples from data byte @p start to @p dst, read by @p read(at, out, n) (n
    /// bytes from data byte at): whole where the samples lie side by side, else in spans of at
    /// most kGatherBytes (a voxel's other components lie between its samples), each sample taken
    /// from its span.
    template <typename Read>
    void gatherRow(std::uint64_t start, std::uint8_t* dst, Read&& read)
    {
        const std::size_t nx = mDims.x;
        if (mStride[0] == 1) {
            read(start, dst, nx * mSize);
            return;
        }
        constexpr std::uint64_t kGatherBytes = 1u << 20;
        const std::uint64_t step = mStride[0] * mSize;
        const std::size_t perSpan = std::size_t(std::max<std::uint64_t>(1, kGatherBytes / step));
        for (std::size_t x = 0; x < nx;) {
            const std::size_t k = std::min(perSpan, nx - x);
            const std::size_t span = std::size_t((k - 1) * step) + mSize;
            mRow.resize(span);
            read(start + x * step, mRow.data(), span);
            for (std::size_t i = 0; i < k; ++i)
                std::memcpy(dst + (x + i) * mSize, mRow.data() + i * step, mSize);
            x += k;
        }
    }

    /// The row from data byte @p start, read on from where the data stand.
    void readRow(std::uint64_t start, std::uint8_t* dst)
    {
        gatherRow(start, dst, [this](std::uint64_t at, std::uint8_t* out, std::size_t n) {
            moveTo(at);
            readBytes(out, n);
        });
    }

    struct Part {
        std::string path;
        long byteSkip = 0;
    };

    std::string mPath;
    VolumeChoice mChoice;
    std::string mChosen;  ///< " (component 1 of 3)", for the description and messages
    Dims mDims;
    std::array<unsigned, 3> mAxes{0, 1, 2};         ///< the NRRD axes of x, y and z
    std::array<std::uint64_t, 3> mStride{1, 1, 1};  ///< theirs, in samples
    std::uint64_t mVolumeStart = 0;                 ///< the data byte of the volume's first voxel
    std::uint64_t mDataBytes = 0;                   ///< all the data's (every volume's)
    std::uint64_t mPos = 0;                         ///< the data byte the stream stands at
    std::uint64_t mStreamEnd = 0;                   ///< where the data of the stream's file end
    SampleType mType = SampleType::U8;
    std::size_t mSize = 1;
    bool mSwap = false;
    bool mGzip = false;
    long mByteSkip = 0;
    std::vector<Part> mParts;  ///< detached data files, when there are several
    std::uint64_t mPartBytes = 0;
    unsigned mLineSkip = 0;  ///< lines each part starts with
    ConversionLoss mLoss;
    std::vector<SourceWarning> mWarnings;
    std::array<double, 3> mSpacing{1, 1, 1};
    Orientation mOrientation;
    std::unique_ptr<detail::VoxelStream> mStream;
    std::vector<std::uint8_t> mBuf, mRow;
};

}  // namespace

std::unique_ptr<SliceSource> openNrrdSource(const std::string& path, const VolumeChoice& choice)
{
    return std::make_unique<NrrdSource>(path, choice);
}

}  // namespace brickcast
