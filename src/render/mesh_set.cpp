// SPDX-License-Identifier: MIT
#include "render/mesh_set.h"
#include "core/parallel.h"

#include "render/render_volume.h"

#include "mesh/mesh_folder.h"
#include "core/error.h"


#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <limits>
#include <map>
#include <unordered_map>

namespace brickcast {

/// A mesh folder's fragments for footprint level of detail: what select() descends through and
/// the fragments it has decoded so far (world space).
struct FootprintFragments {
    /// A decoded fragment: positions, triangles, and the folder's normals where it has them.
    using Fragment = MeshSurface;
    explicit FootprintFragments(mesh::MeshFolder f) : folder(std::move(f)) {}
    mesh::MeshFolder folder;
    glm::dvec3 n{1}, box{1};
    double minVoxel = 1;  ///< world size of a level-0 voxel, its smallest side
    std::vector<std::unordered_map<std::uint64_t, std::size_t>> index;  ///< per level: Z key -> fragment
    std::map<std::pair<std::size_t, std::size_t>, Fragment> decoded;
};

namespace {

/// World position of level-0 voxel coordinate @p x (voxel centres at integers): voxel centres sit
/// at texture coordinates (i + 0.5) / n of the box (render/render_volume.h).
glm::vec3 worldOf(const glm::dvec3& x, const glm::dvec3& n, const glm::dvec3& box)
{
    return glm::vec3(-0.5 * box + (x + 0.5) / n * box);
}

/// Adds decoded triangles whose positions map to world space by @p toWorld.
/// Adds decoded triangles whose positions map to world space by @p toWorld, and whose normals
/// (where the mesh has them) map by @p normalToWorld (the inverse transpose of its Jacobian).
template <typename ToWorld, typename NormalToWorld>
void addTriangles(MeshSurface& s, const mesh::DracoMesh& m, const ToWorld& toWorld, const NormalToWorld& normalToWorld)
{
    const auto base = std::uint32_t(s.positions.size());
    for (std::size_t p = 0; p < m.pointCount(); ++p)
        s.positions.push_back(toWorld(glm::dvec3(m.positions[3 * p], m.positions[3 * p + 1], m.positions[3 * p + 2])));
    if (!m.normals.empty() && s.vertexNormals.size() == base)
        for (std::size_t p = 0; p < m.pointCount(); ++p) {
            const glm::dvec3 n = normalToWorld(glm::dvec3(m.normals[3 * p], m.normals[3 * p + 1], m.normals[3 * p + 2]));
            const double len = glm::length(n);
            s.vertexNormals.push_back(len > 0 ? glm::vec3(n / len) : glm::vec3(0));
        }
    for (std::uint32_t t : m.triangles) s.triangles.push_back(base + t);
}

/// Adds a mesh folder's fragment (level-0 voxel coordinates) to @p s, in world space.
void addFolderTriangles(MeshSurface& s, const mesh::DracoMesh& m, const glm::dvec3& n, const glm::dvec3& box)
{
    addTriangles(s, m, [&](const glm::dvec3& x) { return worldOf(x, n, box); },
                 [&](const glm::dvec3& v) { return v * n / box; });
}

MeshSurface loadOne(const MeshSpec& spec, const MeshPlacement& where)
{
    MeshSurface s;
    s.name = spec.source;
    s.color = glm::vec3(spec.color[0], spec.color[1], spec.color[2]);
    s.opacity = float(spec.opacity);
    s.visible = spec.visible;
    const glm::dvec3 n(double(where.dims.x), double(where.dims.y), double(where.dims.z));
    const glm::dvec3 box = volumeExtent(where.dims, where.spacing);
    std::error_code ec;
    if (std::filesystem::is_directory(spec.source, ec)) {
        const mesh::MeshFolder f = mesh::MeshFolder::open(spec.source);
        const auto& dims = f.details().at("dims");
        if (dims.at(0) != where.dims.x || dims.at(1) != where.dims.y || dims.at(2) != where.dims.z)
            throw ValueError(spec.source + ": its meshes were made from a volume of " + dims.dump() +
                             " voxels, the scene's volume has " + dimsText(where.dims));
        const auto& lods = f.manifest().lods;
        if (spec.footprint) {
            auto fp = std::make_shared<FootprintFragments>(f);
            fp->n = n;
            fp->box = box;
            const glm::dvec3 voxel = voxelExtent(where.dims, where.spacing);
            fp->minVoxel = std::min({voxel.x, voxel.y, voxel.z});
            for (const auto& l : lods) {
                fp->index.emplace_back();
                for (std::size_t i = 0; i < l.positions.size(); ++i) fp->index.back()[mesh::mortonKey(l.positions[i])] = i;
            }
            s.footprint = std::move(fp);
            return s;  // select() fills it for a camera
        }
        if (spec.level < 0 || std::size_t(spec.level) >= lods.size())
            throw ValueError(spec.source + ": has levels 0 to " + std::to_string(lods.size() - 1) +
                             ", not " + std::to_string(spec.level));
        const std::size_t lod = std::size_t(spec.level), count = lods[lod].positions.size();
        // Decoded on every core, a batch at a time (bounds what is held besides the surface).
        constexpr std::size_t kBatch = 64;
        for (std::size_t first = 0; first < count; first += kBatch) {
            std::vector<mesh::DracoMesh> batch(std::min(kBatch, count - first));
            parallelFor(0, batch.size(), [&](std::size_t i) { batch[i] = f.fragment(lod, first + i); });
            for (const mesh::DracoMesh& m : batch) addFolderTriangles(s, m, n, box);
        }
    } else {
        if (spec.level != 0)
            throw ValueError(spec.source + ": a mesh file has one level (0), not " + std::to_string(spec.level));
        const mesh::DracoMesh m = mesh::readMeshFile(spec.source);
        for (double c : m.positions)
            if (!std::isfinite(c)) throw FormatError(spec.source + ": a vertex position is not finite");
        const Orientation& o = where.orientation;
        addTriangles(s, m, [&](const glm::dvec3& p) {
            // voxel = diag(1 / spacing) * axes^T * (p - origin); the axes are orthonormal.
            glm::dvec3 x;
            for (int c = 0; c < 3; ++c) {
                double v = 0;
                for (int r = 0; r < 3; ++r) v += o.axes[std::size_t(r * 3 + c)] * (p[r] - o.origin[std::size_t(r)]);
                x[c] = v / where.spacing[std::size_t(c)];
            }
            return worldOf(x, n, box);
        }, [&](const glm::dvec3& v) {
            glm::dvec3 x;
            for (int c = 0; c < 3; ++c) {
                double w = 0;
                for (int r = 0; r < 3; ++r) w += o.axes[std::size_t(r * 3 + c)] * v[r];
                x[c] = w * where.spacing[std::size_t(c)];
            }
            return x * n / box;
        });
    }
    s.computeNormals();
    return s;
}

}  // namespace

MeshSet MeshSet::load(const std::vector<MeshSpec>& specs, const MeshPlacement& where)
{
    MeshSet set;
    for (const MeshSpec& spec : specs) set.surfaces.push_back(loadOne(spec, where));
    return set;
}

namespace {

/// The fragments of @p fp a camera @p frame sees at their footprint level: from the coarsest
/// level down, a fragment is taken where its level is no coarser than the footprint at its
/// nearest point asks for, else its children (those that exist) are looked at.
std::vector<std::pair<std::size_t, std::size_t>> chooseFragments(const FootprintFragments& fp,
                                                                 const CameraFrame& frame)
{
    const mesh::Manifest& m = fp.folder.manifest();
    const double pixel = 2 * frame.halfHeight / frame.height / fp.minVoxel;  // level-0 voxels
    std::vector<std::pair<std::size_t, std::size_t>> out;
    std::vector<std::pair<std::size_t, std::size_t>> todo;
    const std::size_t top = m.lods.size() - 1;
    for (std::size_t i = 0; i < m.lods[top].positions.size(); ++i) todo.emplace_back(top, i);
    while (!todo.empty()) {
        const auto [k, i] = todo.back();
        todo.pop_back();
        const auto& pos = m.lods[k].positions[i];
        const double scale = std::ldexp(1.0, int(k)), side = double(m.chunkShape[0]) * scale;
        glm::dvec3 lo, hi;
        for (int a = 0; a < 3; ++a) {
            const double x0 = double(pos[std::size_t(a)]) * side + double(m.vertexOffsets[k][std::size_t(a)]);
            lo[a] = -0.5 * fp.box[a] + (x0 + 0.5) / fp.n[a] * fp.box[a];
            hi[a] = -0.5 * fp.box[a] + (x0 + side + 0.5) / fp.n[a] * fp.box[a];
        }
        const double dist = glm::length(glm::clamp(frame.position, lo, hi) - frame.position);
        const double footprint = frame.projection == Projection::Perspective ? dist * pixel : pixel;
        const auto level = std::size_t(std::floor(std::log2(std::max(footprint, 1.0))));
        if (k == 0 || k <= level) {
            out.emplace_back(k, i);
            continue;
        }
        for (std::uint32_t c = 0; c < 8; ++c) {
            const std::array<std::uint32_t, 3> child = {2 * pos[0] + (c & 1u), 2 * pos[1] + ((c >> 1) & 1u),
                                                        2 * pos[2] + ((c >> 2) & 1u)};
            auto it = fp.index[k - 1].find(mesh::mortonKey(child));
            if (it != fp.index[k - 1].end()) todo.emplace_back(k - 1, it->second);
        }
    }
    std::sort(out.begin(), out.end());
    return out;
}

}  // namespace

void MeshSurface::computeNormals()
{
    const bool given = vertexNormals.size() == positions.size() && !positions.empty();
    faceNormals.assign(triangleCount(), glm::vec3(0));
    std::vector<glm::dvec3> sums(given ? 0 : positions.size(), glm::dvec3(0));
    for (std::size_t t = 0; t < triangleCount(); ++t) {
        const glm::dvec3 a(positions[triangles[3 * t]]), b(positions[triangles[3 * t + 1]]),
            c(positions[triangles[3 * t + 2]]);
        const glm::dvec3 n = glm::cross(b - a, c - a);  // twice the area, along the normal
        const double len = glm::length(n);
        if (len > 0) faceNormals[t] = glm::vec3(n / len);
        if (!given)
            for (int k = 0; k < 3; ++k) sums[triangles[3 * t + std::size_t(k)]] += n;
    }
    if (given) return;  // the file's own (a mesh folder's: the volume's gradient)
    // Vertices at one position (copies on the faces between a folder's fragments) share their
    // sums: sorted by position, each run added up.
    std::vector<std::uint32_t> order(positions.size());
    for (std::uint32_t v = 0; v < order.size(); ++v) order[v] = v;
    auto less = [&](std::uint32_t a, std::uint32_t b) {
        const glm::vec3 &p = positions[a], &q = positions[b];
        return p.x != q.x ? p.x < q.x : p.y != q.y ? p.y < q.y : p.z < q.z;
    };
    std::sort(order.begin(), order.end(), less);
    vertexNormals.resize(positions.size());
    for (std::size_t first = 0; first < order.size();) {
        std::size_t end = first + 1;
        glm::dvec3 n = sums[order[first]];
        while (end < order.size() && positions[order[end]] == positions[order[first]]) n += sums[order[end++]];
        const double len = glm::length(n);
        for (std::size_t k = first; k < end; ++k) vertexNormals[order[k]] = len > 0 ? glm::vec3(n / len) : glm::vec3(0);
        first = end;
    }
}

bool MeshSet::select(const CameraFrame& frame)
{
    bool changed = false;
    for (MeshSurface& s : surfaces) {
        if (!s.footprint) continue;
        FootprintFragments& fp = *s.footprint;
        auto chosen = chooseFragments(fp, frame);
        if (s.selected && chosen == s.fragments) continue;
        s.positions.clear();
        s.triangles.clear();
        s.vertexNormals.clear();
        bool normals = true;
        // Fragments not decoded before, on every core.
        std::vector<std::pair<std::size_t, std::size_t>> missing;
        for (const auto& key : chosen)
            if (!fp.decoded.count(key)) missing.push_back(key);
        std::vector<FootprintFragments::Fragment> fresh(missing.size());
        parallelFor(0, missing.size(), [&](std::size_t m) {
            addFolderTriangles(fresh[m], fp.folder.fragment(missing[m].first, missing[m].second), fp.n, fp.box);
        });
        for (std::size_t m = 0; m < missing.size(); ++m) fp.decoded.emplace(missing[m], std::move(fresh[m]));
        for (const auto& key : chosen) {
            const auto it = fp.decoded.find(key);
            const auto base = std::uint32_t(s.positions.size());
            s.positions.insert(s.positions.end(), it->second.positions.begin(), it->second.positions.end());
            for (std::uint32_t t : it->second.triangles) s.triangles.push_back(base + t);
            normals &= it->second.vertexNormals.size() == it->second.positions.size();
            if (normals)
                s.vertexNormals.insert(s.vertexNormals.end(), it->second.vertexNormals.begin(), it->second.vertexNormals.end());
        }
        if (!normals) s.vertexNormals.clear();
        s.computeNormals();
        s.fragments = std::move(chosen);
        s.selected = true;
        changed = true;
    }
    if (changed) mPrepared = false;
    return changed;
}

void MeshSet::setVisible(std::size_t index, bool visible)
{
    MeshSurface& s = surfaces.at(index);
    if (s.visible != visible) mPrepared = false;
    s.visible = visible;
}

bool MeshSet::empty() const
{
    return std::none_of(surfaces.begin(), surfaces.end(),
                        [](const MeshSurface& s) { return s.visible && !s.triangles.empty(); });
}

std::size_t MeshSet::triangleCount() const
{
    std::size_t n = 0;
    for (const MeshSurface& s : surfaces) n += s.triangleCount();
    return n;
}

void MeshSet::prepare() const
{
    if (mPrepared) return;
    mTris.clear();
    mNodes.clear();
    for (std::size_t si = 0; si < surfaces.size(); ++si) {
        const MeshSurface& s = surfaces[si];
        if (!s.visible) continue;
        for (std::size_t t = 0; t < s.triangleCount(); ++t)
        {
            const std::uint32_t ia = s.triangles[3 * t], ib = s.triangles[3 * t + 1], ic = s.triangles[3 * t + 2];
            mTris.push_back({glm::dvec3(s.positions[ia]), glm::dvec3(s.positions[ib]), glm::dvec3(s.positions[ic]),
                             ia, ib, ic, std::uint32_t(si), std::uint32_t(t)});
        }
    }
    if (!mTris.empty()) build(0, std::uint32_t(mTris.size()));
    mPrepared = true;
}

/// A bounding-volume hierarchy, split at the median of the longest axis of the centroids.
std::uint32_t MeshSet::build(std::uint32_t first, std::uint32_t count) const
{
    const auto index = std::uint32_t(mNodes.size());
    mNodes.emplace_back();
    glm::dvec3 lo(std::numeric_limits<double>::infinity()), hi(-std::numeric_limits<double>::infinity());
    glm::dvec3 clo = lo, chi = hi;
    for (std::uint32_t i = first; i < first + count; ++i) {
        const Tri& t = mTris[i];
        lo = glm::min(lo, glm::min(t.a, glm::min(t.b, t.c)));
        hi = glm::max(hi, glm::max(t.a, glm::max(t.b, t.c)));
        const glm::dvec3 c = (t.a + t.b + t.c) / 3.0;
        clo = glm::min(clo, c);
        chi = glm::max(chi, c);
    }
    mNodes[index].lo = lo;
    mNodes[index].hi = hi;
    if (count <= 4) {
        mNodes[index].first = first;
        mNodes[index].count = count;
        return index;
    }
    const glm::dvec3 ext = chi - clo;
    const int axis = ext.x >= ext.y && ext.x >= ext.z ? 0 : (ext.y >= ext.z ? 1 : 2);
    const std::uint32_t half = count / 2;
    std::nth_element(mTris.begin() + first, mTris.begin() + first + half, mTris.begin() + first + count,
                     [axis](const Tri& a, const Tri& b) {
                         return a.a[axis] + a.b[axis] + a.c[axis] < b.a[axis] + b.b[axis] + b.c[axis];
                     });
    const std::uint32_t left = build(first, half);
    const std::uint32_t right = build(first + half, count - half);
    mNodes[index].left = left;
    mNodes[index].right = right;
    return index;
}

std::optional<MeshHit> MeshSet::intersect(const Ray& ray, double tMin, double tMax) const
{
    prepare();
    if (mNodes.empty()) return std::nullopt;
    const glm::dvec3 inv = 1.0 / ray.dir;
    double best = tMax, bu = 0, bv = 0;
    const Tri* hit = nullptr;
    std::uint32_t stack[64];
    int top = 0;
    stack[top++] = 0;
    while (top > 0) {
        const Node& node = mNodes[stack[--top]];
        // Slab test; a zero direction component gives +-inf and still works unless the origin
        // lies on the slab's plane (0 * inf), where the box is taken as met.
        double t0 = tMin, t1 = best;
        for (int a = 0; a < 3; ++a) {
            double ta = (node.lo[a] - ray.origin[a]) * inv[a], tb = (node.hi[a] - ray.origin[a]) * inv[a];
            if (std::isnan(ta) || std::isnan(tb)) continue;
            if (ta > tb) std::swap(ta, tb);
            t0 = std::max(t0, ta);
            t1 = std::min(t1, tb);
        }
        if (t0 > t1) continue;
        if (node.count == 0) {
            stack[top++] = node.left;
            stack[top++] = node.right;
            continue;
        }
        for (std::uint32_t i = node.first; i < node.first + node.count; ++i) {
            // Moller-Trumbore.
            const Tri& tri = mTris[i];
            const glm::dvec3 e1 = tri.b - tri.a, e2 = tri.c - tri.a;
            const glm::dvec3 p = glm::cross(ray.dir, e2);
            const double det = glm::dot(e1, p);
            if (det == 0) continue;
            const double invDet = 1 / det;
            const glm::dvec3 s = ray.origin - tri.a;
            const double u = glm::dot(s, p) * invDet;
            if (u < 0 || u > 1) continue;
            const glm::dvec3 q = glm::cross(s, e1);
            const double v = glm::dot(ray.dir, q) * invDet;
            if (v < 0 || u + v > 1) continue;
            const double t = glm::dot(e2, q) * invDet;
            if (t > tMin && t < best) {
                best = t;
                bu = u;
                bv = v;
                hit = &tri;
            }
        }
    }
    if (!hit) return std::nullopt;
    MeshHit h;
    h.t = best;
    h.surface = hit->surface;
    const MeshSurface& s = surfaces[hit->surface];
    const glm::dvec3 n = (1 - bu - bv) * glm::dvec3(s.vertexNormals[hit->ia]) + bu * glm::dvec3(s.vertexNormals[hit->ib]) +
                         bv * glm::dvec3(s.vertexNormals[hit->ic]);
    const double len = glm::length(n);
    h.normal = len > 0 ? n / len : glm::dvec3(s.faceNormals[hit->index]);
    return h;
}

}  // namespace brickcast
