// SPDX-License-Identifier: MIT
// The GLSL side of meshes with the volume: a MeshSet in GL buffers, rasterised (shaders/
// mesh_raster.vert, .frag) for the ray caster's camera at the image's size into three textures
// the kernel reads at each ray's pixel (BC_EFFECT_MESHES): the nearest surface's world position,
// its face normal, and its mesh's colour and opacity. The pass runs again only when the camera
// frame or a mesh's visibility changes. Rays are cast at pixel centres (full images and the
// sampler's nodes alike), where the rasteriser samples too; a point elsewhere reads the surface
// of the pixel it lies in.
#pragma once

#include "gl/objects.h"
#include "gl/shader.h"
#include "render/camera.h"
#include "render/mesh_set.h"

#include <vector>

namespace brickcast {

class MeshLayer {
public:
    /// Uploads @p meshes, which it keeps (needs a current GL 4.5 context). @throw GlError.
    explicit MeshLayer(MeshSet meshes);
    ~MeshLayer();
    MeshLayer(const MeshLayer&) = delete;
    MeshLayer& operator=(const MeshLayer&) = delete;

    /// Rasterises the visible meshes for @p frame, whose RaycastParams @p params holds (the
    /// kernel's uniform buffer), unless the last pass was for the same frame and visibility.
    void render(const gl::Buffer& params, const CameraFrame& frame);
    /// Binds the three textures to units 5 (position), 6 (normal) and 7 (colour).
    void bind() const;

    std::size_t surfaceCount() const { return mSurfaces.size(); }
    void setVisible(std::size_t surface, bool visible);
    bool visible(std::size_t surface) const { return mSurfaces.at(surface).visible; }
    const MeshSet& meshes() const { return mMeshes; }
    /// Passes run so far (tests: a frame that did not change draws nothing).
    std::size_t passes() const { return mPasses; }
    /// Seconds the passes took, choosing footprint fragments and uploading them included.
    double seconds() const { return mSeconds; }
    /// Triangles the last pass drew.
    std::size_t trianglesDrawn() const { return mTrianglesDrawn; }

private:
    struct Surface {
        std::size_t firstIndex = 0, indexCount = 0, firstFace = 0;
        glm::vec4 color{1};
        bool visible = true;
    };
    void resize(int width, int height);
    void upload();  ///< mMeshes' triangles into the buffers (keeps each surface's visibility)

    MeshSet mMeshes;
    std::vector<Surface> mSurfaces;
    gl::Program mProgram;
    gl::Buffer mVertices, mVertexNormals, mIndices, mFaceNormals;
    GLuint mVao = 0, mFbo = 0, mDepth = 0;
    GLuint mTextures[3] = {0, 0, 0};
    int mWidth = 0, mHeight = 0;
    bool mDirty = true;
    CameraFrame mLastFrame;
    std::size_t mPasses = 0, mTrianglesDrawn = 0;
    double mSeconds = 0;
};

}  // namespace brickcast
