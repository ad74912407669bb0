// SPDX-License-Identifier: MIT
// A float or double grid of an OpenVDB file (fog volume, level set or any scalar grid), sampled
// over its active voxels' bounding box; outside the active set a voxel has the grid's background.
#include "sources/slice_source.h"
#include "core/parallel.h"

#include "core/error.h"
#include "core/interrupt.h"

#include <openvdb/openvdb.h>


#include <fcntl.h>
#include <poll.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <csignal>
#include <cstring>
#include <type_traits>
#include <vector>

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
        // workers (the bounding box, a threaded reduction, is taken by the caller).
        return file.readGrid(gridName);
    } catch (const std::exception& e) {
        throw FormatError(path + ": grid '" + gridName + "' cannot be read (" + e.what() +
                          "); the file may be damaged");
    }
}

/// Frees a float or double grid's nodes on this thread, as Tree::clear does with parallel loops:
/// a forked child has none of its parent's TBB workers. Other grids are left to the exit.
void releaseSerially(openvdb::GridBase::Ptr grid)
{
    auto release = [](auto& tree) {
        using TreeT = std::decay_t<decltype(tree)>;
        std::vector<typename TreeT::LeafNodeType*> leaves;
        tree.stealNodes(leaves);
        for (auto* leaf : leaves) delete leaf;
        std::vector<typename TreeT::RootNodeType::ChildNodeType*> tops;
        tree.stealNodes(tops);
        for (auto* node : tops) delete node;  // its children, now without leaves, with it
    };
    if (auto f = openvdb::gridPtrCast<openvdb::FloatGrid>(grid))
        release(f->tree());
    else if (auto d = openvdb::gridPtrCast<openvdb::DoubleGrid>(grid))
        release(d->tree());
    else
        new openvdb::GridBase::Ptr(std::move(grid));  // never destroyed: the child exits
}

/// OpenVDB's reader does not only throw on a damaged file: a buffer whose stored size lies
/// (found by mutating half-float grids) makes it write past its heap blocks, and the process
/// aborts or faults, sometimes only later. So the grid is read once in a child process first;
/// only when that read (and the freeing of what it read) ends normally is it read here. A
/// failure there is reported as it would be here, a crash as a damaged file, and an interrupt
/// ends the child at once.
void trialLoad(const std::string& path, const std::string& gridName)
{
    int fds[2];
    if (::pipe2(fds, O_CLOEXEC) != 0)
        throw IoError(path + ": cannot start the trial read (pipe: " + std::strerror(errno) + ")");
    const pid_t parent = ::getpid();
    const pid_t child = ::fork();
    if (child < 0) {
        ::close(fds[0]);
        ::close(fds[1]);
        throw IoError(path + ": cannot start the trial read (fork: " + std::strerror(errno) + ")");
    }
    if (child == 0) {
        ::close(fds[0]);
        ::prctl(PR_SET_PDEATHSIG, SIGKILL);  // never outlives the conversion
        if (::getppid() != parent) ::_exit(1);  // the parent went before prctl
        // Ctrl-C reaches the whole process group: the parent ends the child (SIGKILL) and
        // reports the interrupt, so the child must not die of it first.
        for (int sig : {SIGINT, SIGTERM, SIGHUP}) std::signal(sig, SIG_IGN);
        // glibc's own report of the heap damage ("free(): invalid pointer") would be a second
        // error line; what the child found comes back through the pipe.
        if (const int null = ::open("/dev/null", O_WRONLY); null >= 0) ::dup2(null, 2);
        std::string error;
        try {
            releaseSerially(loadGrid(path, gridName));
        } catch (const std::exception& e) {
            error = e.what();
        }
        for (std::size_t done = 0; done < error.size();) {
            const ssize_t n = ::write(fds[1], error.data() + done, error.size() - done);
            if (n < 0 && errno == EINTR) continue;
            if (n <= 0) break;
            done += std::size_t(n);
        }
        ::_exit(error.empty() ? 0 : 1);  // no destructors or atexit handlers of the parent's
    }
    ::close(fds[1]);
    // The child's message is read as it comes (a long one fills the pipe and would block the
    // child), up to its end of file, then the child is reaped.
    std::string error;
    constexpr std::size_t kMaxMessage = 1 << 20;
    int status = 0;
    auto endChild = [&] {
        ::kill(child, SIGKILL);
        while (::waitpid(child, &status, 0) < 0 && errno == EINTR) {
        }
        ::close(fds[0]);
    };
    for (bool open = true; open;) {
        if (interruptRequested().load()) {
            endChild();
            throw Interrupted();
        }
        pollfd p{fds[0], POLLIN, 0};
        const int ready = ::poll(&p, 1, 10);
        if (ready < 0 && errno != EINTR) {
            const int err = errno;
            endChild();
            throw IoError(path + ": lost the trial read (poll: " + std::strerror(err) + ")");
        }
        if (ready <= 0) continue;
        char buf[4096];
        const ssize_t n = ::read(fds[0], buf, sizeof buf);
        if (n < 0 && errno == EINTR) continue;
        if (n <= 0) {
            open = false;
        } else if (error.size() < kMaxMessage) {
            error.append(buf, std::size_t(n));
        }
    }
    ::close(fds[0]);
    while (::waitpid(child, &status, 0) < 0) {
        if (errno != EINTR)
            throw IoError(path + ": lost the trial read (waitpid: " + std::strerror(errno) + ")");
    }
    checkInterrupt();  // one that came while the child ended
    if (WIFEXITED(status) && WEXITSTATUS(status) == 0) return;
    if (WIFEXITED(status) && !error.empty()) throw FormatError(error);
    if (WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL)
        throw IoError(path + ": the trial read of grid '" + gridName +
                      "' was killed (perhaps for lack of memory)");
    if (WIFSIGNALED(status))
        throw FormatError(path + ": grid '" + gridName + "' crashes OpenVDB's reader (" +
                          strsignal(WTERMSIG(status)) + "); the file is damaged");
    // A failure without a message: the child did not get to write one (a crash that a handler,
    // such as AddressSanitizer's, turned into an exit status).
    if (WIFEXITED(status) && error.empty())
        throw FormatError(path + ": grid '" + gridName + "' crashes OpenVDB's reader (it ended with status " +
                          std::to_string(WEXITSTATUS(status)) + " and no message); the file is damaged");
    throw FormatError(path + ": the trial read of grid '" + gridName + "' ended with status " +
                      std::to_string(WIFEXITED(status) ? WEXITSTATUS(status) : -1));
}

class VdbSource final : public SliceSource {
public:
    VdbSource(const std::string& path, const std::string& gridName) : mPath(path)
    {
        trialLoad(path, gridName);
        openvdb::GridBase::Ptr base = loadGrid(path, gridName);
        const auto d = openvdb::gridPtrCast<openvdb::DoubleGrid>(base);
        if (d) {
            // The same tree with each value rounded to float: tiles stay tiles, and inactive
            // values (a level set's inside) stay as they are. Copying only the active voxels
            // wrote one voxel of each active tile and lost the inside of double level sets.
            auto f = openvdb::FloatGrid::create(std::make_shared<openvdb::FloatTree>(d->tree()));
            f->setTransform(d->transform().copy());
            f->setGridClass(d->getGridClass());
            mGrid = f;
        } else {
            mGrid = openvdb::gridPtrCast<openvdb::FloatGrid>(base);
        }
        if (!mGrid) throw FormatError(path + ": grid '" + gridName + "' is a " + base->valueType() + " grid (expected float or double)");
        mBox = mGrid->evalActiveVoxelBoundingBox();
        if (mBox.empty()) throw FormatError(path + ": grid '" + gridName + "' has no active voxels");
        if (d) countLoss(*d, mBox);  // the float tree's box is the double one's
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
        parallelFor(0, count * ny, [&](std::size_t row) {
            auto acc = mGrid->getConstAccessor();
            int k = int(z0 + row / ny) + mBox.min().z(), j = int(y0 + row % ny) + mBox.min().y();
            for (std::size_t i = 0; i < nx; ++i)
                out[row * nx + i] = acc.getValue(openvdb::Coord(int(i) + mBox.min().x(), j, k));
        });
    }

private:
    /// The voxels of @p box whose double value float rounds, each tile and the background
    /// counted for the voxels of the box they cover. Counted once, here.
    void countLoss(const openvdb::DoubleGrid& d, const openvdb::CoordBBox& box)
    {
        std::uint64_t covered = 0;
        for (auto it = d.tree().cbeginValueAll(); it; ++it) {
            openvdb::CoordBBox part = it.getBoundingBox();
            part.intersect(box);
            if (part.empty()) continue;
            covered += part.volume();
            mLoss.add(*it, float(*it), part.volume());
        }
        mLoss.add(d.background(), float(d.background()), box.volume() - covered);
    }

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
