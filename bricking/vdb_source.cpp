// SPDX-License-Identifier: MIT
// A float or double grid of an OpenVDB file (fog volume, level set or any scalar grid), sampled
// over its active voxels' bounding box; outside the active set a voxel has the grid's background.
#include "bricking/slice_source.h"

#include "core/error.h"
#include "core/interrupt.h"

#include <openvdb/openvdb.h>

#include <tbb/parallel_for.h>

#include <fcntl.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstring>
#include <thread>

namespace brickcast {

namespace {

/// Opens @p path and reads its grid @p gridName, every failure as a FormatError naming both.
openvdb::GridBase::Ptr loadGrid(const std::string& path, const std::string& gridName)
{
    openvdb::initialize();
    openvdb::io::File file(path);
    file.setCopyMaxBytes(0);
    try {
        file.open(false);
    } catch (const std::exception& e) {
        throw FormatError(path + ": not a readable OpenVDB file (" + std::string(e.what()) + ")");
    }
    if (!file.hasGrid(gridName)) {
        std::string names;
        for (auto it = file.beginName(); it != file.endName(); ++it)
            names += (names.empty() ? "" : ", ") + *it;
        throw FormatError(path + ": no grid named '" + gridName +
                          "' (the file has: " + (names.empty() ? "none" : names) + ")");
    }
    // OpenVDB trusts the file: a damaged one throws whatever its parts throw (bad_alloc for a
    // size read from garbage, a map type it does not know, Blosc's own complaints).
    try {
        // Serial, also in the trial's child: a forked process has none of its parent's TBB
        // workers, so nothing here may wait for them (the bounding box, a threaded reduction, is
        // taken by the caller).
        return file.readGrid(gridName);
    } catch (const std::exception& e) {
        throw FormatError(path + ": grid '" + gridName + "' cannot be read (" + e.what() +
                          "); the file may be damaged");
    }
}

/// OpenVDB's reader does not only throw on a damaged file: a buffer whose stored size lies
/// (found by mutating half-float grids) makes it write past its heap blocks, and the process
/// aborts or faults, sometimes only later. So the grid is read once in a child process first;
/// only when that read ends normally is it read here. A failure there is reported as it would be
/// here, a crash as a damaged file, and an interrupt ends the child at once.
void trialLoad(const std::string& path, const std::string& gridName)
{
    int fds[2];
    if (::pipe(fds) != 0)
        throw IoError(path + ": cannot start the trial read (pipe: " + std::strerror(errno) + ")");
    const pid_t child = ::fork();
    if (child < 0) {
        ::close(fds[0]);
        ::close(fds[1]);
        throw IoError(path + ": cannot start the trial read (fork: " + std::strerror(errno) + ")");
    }
    if (child == 0) {
        ::close(fds[0]);
        ::prctl(PR_SET_PDEATHSIG, SIGKILL);  // never outlives the conversion
        for (int sig : {SIGINT, SIGTERM, SIGHUP, SIGALRM}) std::signal(sig, SIG_DFL);
        // glibc's own report of the heap damage ("free(): invalid pointer") would be a second
        // error line; what the child found comes back through the pipe.
        if (const int null = ::open("/dev/null", O_WRONLY); null >= 0) ::dup2(null, 2);
        std::string error;
        try {
            loadGrid(path, gridName);
        } catch (const std::exception& e) {
            error = e.what();
        }
        for (std::size_t done = 0; done < error.size();) {
            const ssize_t n = ::write(fds[1], error.data() + done, error.size() - done);
            if (n <= 0) break;
            done += std::size_t(n);
        }
        ::_exit(error.empty() ? 0 : 1);  // no destructors or atexit handlers of the parent's
    }
    ::close(fds[1]);
    int status = 0;
    for (;;) {
        if (interruptRequested().load()) {
            ::kill(child, SIGKILL);
            while (::waitpid(child, &status, 0) < 0 && errno == EINTR) {
            }
            ::close(fds[0]);
            throw Interrupted();
        }
        const pid_t r = ::waitpid(child, &status, WNOHANG);
        if (r == child) break;
        if (r < 0 && errno != EINTR) {
            ::close(fds[0]);
            throw IoError(path + ": lost the trial read (waitpid: " + std::strerror(errno) + ")");
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    std::string error;
    char buf[4096];
    for (ssize_t n; (n = ::read(fds[0], buf, sizeof buf)) != 0;) {
        if (n < 0 && errno == EINTR) continue;
        if (n < 0) break;
        error.append(buf, std::size_t(n));
    }
    ::close(fds[0]);
    if (WIFEXITED(status) && WEXITSTATUS(status) == 0) return;
    if (WIFEXITED(status) && !error.empty()) throw FormatError(error);
    if (WIFSIGNALED(status))
        throw FormatError(path + ": grid '" + gridName + "' crashes OpenVDB's reader (" +
                          strsignal(WTERMSIG(status)) + "); the file is damaged");
    throw FormatError(path + ": the trial read of grid '" + gridName + "' ended with status " +
                      std::to_string(WIFEXITED(status) ? WEXITSTATUS(status) : -1));
}

class VdbSource final : public SliceSource {
public:
    VdbSource(const std::string& path, const std::string& gridName) : mPath(path)
    {
        trialLoad(path, gridName);
        openvdb::GridBase::Ptr base = loadGrid(path, gridName);
        if (auto d = openvdb::gridPtrCast<openvdb::DoubleGrid>(base)) {
            auto f = openvdb::FloatGrid::create(float(d->background()));
            f->setTransform(d->transform().copy());
            auto acc = f->getAccessor();
            // Counted here, where the doubles become floats: every active voxel, once.
            for (auto it = d->cbeginValueOn(); it; ++it) {
                acc.setValue(it.getCoord(), float(*it));
                mLoss.add(*it, float(*it));
            }
            mGrid = f;
        } else {
            mGrid = openvdb::gridPtrCast<openvdb::FloatGrid>(base);
        }
        if (!mGrid) throw FormatError(path + ": grid '" + gridName + "' is a " + base->valueType() + " grid (expected float or double)");
        mBox = mGrid->evalActiveVoxelBoundingBox();
        if (mBox.empty()) throw FormatError(path + ": grid '" + gridName + "' has no active voxels");
        openvdb::Coord dim = mBox.dim();
        mDims = {std::size_t(dim.x()), std::size_t(dim.y()), std::size_t(dim.z())};
        // A linear transform (scale, rotation, translation) is carried through: each index axis's
        // world step is its spacing times its direction. Frustum maps have no such form.
        const openvdb::math::Transform& xform = mGrid->transform();
        if (!xform.isLinear())
            throw FormatError(path + ": grid '" + gridName + "' has a " + xform.mapType() +
                              " transform (expected a linear one: scale, rotation, translation)");
        const openvdb::Vec3d o = xform.indexToWorld(openvdb::Vec3d(mBox.min().asVec3d()));
        for (int c = 0; c < 3; ++c) {
            openvdb::Vec3d step =
                xform.indexToWorld(mBox.min().asVec3d() + openvdb::Vec3d(c == 0, c == 1, c == 2)) -
                o;
            const double len = step.length();
            if (!(len > 0) || !std::isfinite(len))
                throw FormatError(path + ": grid '" + gridName +
                                  "' has a degenerate transform (index axis " + std::to_string(c) +
                                  " has no length)");
            mSpacing[std::size_t(c)] = len;
            for (int r = 0; r < 3; ++r) mOrientation.axes[std::size_t(r * 3 + c)] = step[r] / len;
        }
        mOrientation.origin = {o.x(), o.y(), o.z()};
        mDescription = "vdb " + path + " grid " + gridName + " (" + mGrid->gridClassToString(mGrid->getGridClass()) + ")";
    }

    Dims dims() const override { return mDims; }
    ValueType type() const override { return ValueType::F32; }
    std::array<double, 3> spacing() const override { return mSpacing; }
    Orientation orientation() const override { return mOrientation; }
    std::string description() const override { return mDescription; }
    ConversionLoss loss() const override { return mLoss; }

    void readSlab(std::size_t z0, std::size_t count, float* out) override
    {
        readRows(z0, count, 0, mDims.y, out);
    }
    /// The grid is in memory (a double grid already as floats, its loss counted once).
    bool readsRows() const override { return true; }
    void readRows(std::size_t z0, std::size_t count, std::size_t y0, std::size_t y1,
                  float* out) override
    {
        const std::size_t nx = mDims.x, ny = y1 - y0;
        tbb::parallel_for(std::size_t(0), count * ny, [&](std::size_t row) {
            auto acc = mGrid->getConstAccessor();
            int k = int(z0 + row / ny) + mBox.min().z(), j = int(y0 + row % ny) + mBox.min().y();
            for (std::size_t i = 0; i < nx; ++i)
                out[row * nx + i] = acc.getValue(openvdb::Coord(int(i) + mBox.min().x(), j, k));
        });
    }

private:
    std::string mPath, mDescription;
    openvdb::FloatGrid::Ptr mGrid;
    openvdb::CoordBBox mBox;
    Dims mDims;
    std::array<double, 3> mSpacing{1, 1, 1};
    Orientation mOrientation;
    ConversionLoss mLoss;
};

}  // namespace

std::unique_ptr<SliceSource> openVdbSource(const std::string& path, const std::string& grid)
{
    return std::make_unique<VdbSource>(path, grid);
}

}  // namespace brickcast
