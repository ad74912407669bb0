// SPDX-License-Identifier: MIT
// Triangle meshes shown with the volume (docs/meshes.md, scenes' "meshes"): loaded in world
// space, each with a colour and an opacity. The GLSL path rasterises them (render/mesh_layer.h);
// the CPU reference intersects rays with them here. A ray's volume integration stops at the
// nearest surface it meets; the surface is shaded (Blinn-Phong with the headlight, the scene's
// shading coefficients, its interpolated vertex normal on both sides) and composited with its
// opacity, and
// where that is below 1 the ray goes on through the volume behind it. Only the nearest surface
// of all meshes counts along a ray.
#pragma once

#include "render/camera.h"
#include "sources/slice_source.h"
#include "sources/volume.h"

#include <glm/glm.hpp>

#include <array>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace brickcast {

/// A scene's mesh entry.
struct MeshSpec {
    std::string source;  ///< a mesh folder (brickcast mesh), .drc, .ply, .obj or .stl
    std::array<double, 3> color{0.9, 0.85, 0.8};
    double opacity = 1;  ///< in (0, 1]
    /// Mesh folders: the level read (0: full resolution). Other files have one level.
    int level = 0;
    /// Mesh folders: each fragment's level chosen per camera as bricks choose theirs (the finest
    /// whose voxel is not larger than a pixel's footprint at the fragment's nearest point).
    bool footprint = false;
    bool visible = true;
    bool operator==(const MeshSpec& o) const
    {
        return source == o.source && color == o.color && opacity == o.opacity && level == o.level &&
               footprint == o.footprint && visible == o.visible;
    }
};

/// Where the volume lies: what maps mesh coordinates to world space.
struct MeshPlacement {
    Dims dims;                           ///< level-0 voxels
    std::array<double, 3> spacing{1, 1, 1};
    Orientation orientation;             ///< the physical frame of .drc/.ply/.obj positions
};

struct FootprintFragments;  // mesh_set.cpp

struct MeshSurface {
    std::string name;
    std::vector<glm::vec3> positions;       ///< world space
    std::vector<std::uint32_t> triangles;   ///< 3 per triangle
    std::vector<glm::vec3> faceNormals;     ///< unit, one per triangle (zero for a degenerate one)
    /// Unit, one per vertex: the file's own where it has them (`brickcast mesh --normals`: the
    /// volume's gradient), else the area-weighted mean of the faces around its position
    /// (vertices at one position share it, so pieces of a mesh folder meet without a crease).
    /// Shading interpolates them across a triangle; zero where they cancel (the face normal is
    /// used).
    std::vector<glm::vec3> vertexNormals;
    glm::vec3 color{1};
    float opacity = 1;
    bool visible = true;
    /// A mesh folder under footprint level of detail: positions, triangles and normals are those
    /// of the fragments MeshSet::select() chose for the last camera.
    std::shared_ptr<FootprintFragments> footprint;  ///< shared by copies: the folder and what was decoded
    std::vector<std::pair<std::size_t, std::size_t>> fragments;  ///< footprint: the (level, fragment)s held
    bool selected = false;  ///< footprint: select() has run
    std::size_t triangleCount() const { return triangles.size() / 3; }
    /// Makes faceNormals, and vertexNormals unless there is one per vertex already.
    void computeNormals();
};

/// What a ray meets first.
struct MeshHit {
    double t = 0;             ///< along the ray
    glm::dvec3 normal{0};     ///< unit: the vertex normals interpolated at the hit (else the face's)
    std::size_t surface = 0;  ///< index in MeshSet::surfaces
};

class MeshSet {
public:
    MeshSet() = default;
    /// Loads every entry of @p specs, mapped into the world box of a volume placed by @p where.
    /// Mesh folders hold level-0 voxel coordinates (their dims must be the volume's); other files
    /// hold physical coordinates: orientation axes * (spacing * voxel index) + origin.
    /// @throw IoError / FormatError naming the file, ValueError for a level the folder lacks or
    /// dims that differ.
    static MeshSet load(const std::vector<MeshSpec>& specs, const MeshPlacement& where);

    std::vector<MeshSurface> surfaces;

    bool empty() const;  ///< no visible triangle
    /// Shows or hides surface @p index (rays ignore hidden ones).
    void setVisible(std::size_t index, bool visible);
    std::size_t triangleCount() const;
    /// The nearest visible triangle @p ray meets with @p tMin < t < @p tMax (the camera's near
    /// and far planes), in double precision. Builds its search structure on first use (not
    /// thread-safe before).
    std::optional<MeshHit> intersect(const Ray& ray, double tMin,
                                     double tMax = std::numeric_limits<double>::infinity()) const;
    /// Builds the search structure now (call before intersecting from several threads).
    void prepare() const;
    /// Chooses the fragments of footprint surfaces for @p frame (loading those not read before)
    /// and rebuilds their triangles. True when any surface changed.
    bool select(const CameraFrame& frame);

private:
    struct Node {
        glm::dvec3 lo, hi;
        std::uint32_t first = 0, count = 0;  ///< leaves: triangles [first, first + count)
        std::uint32_t left = 0, right = 0;   ///< inner nodes (count == 0)
    };
    struct Tri {
        glm::dvec3 a, b, c;  ///< positions; their vertex indices follow
        std::uint32_t ia, ib, ic;
        std::uint32_t surface, index;
    };
    mutable std::vector<Node> mNodes;
    mutable std::vector<Tri> mTris;
    mutable bool mPrepared = false;
    std::uint32_t build(std::uint32_t first, std::uint32_t count) const;
};

/// The near plane both mesh paths clip at: a surface closer to the camera than this (along the
/// view direction, world units) is not drawn.
constexpr double kMeshNearPlane = 1e-2;
constexpr double kMeshFarPlane = 1e3;

}  // namespace brickcast
