// SPDX-License-Identifier: MIT
#include "render/mesh_layer.h"

#include "core/error.h"
#include "core/stopwatch.h"
#include "gl/gl.h"

#include <string>

namespace brickcast {

namespace {

std::vector<gl::Define> rasterDefines()
{
    auto number = [](double v) {
        std::string s = std::to_string(v);
        return s;
    };
    return {{"BC_MESH_NEAR", number(kMeshNearPlane)}, {"BC_MESH_FAR", number(kMeshFarPlane)}};
}

bool sameFrame(const CameraFrame& a, const CameraFrame& b)
{
    return a.projection == b.projection && a.position == b.position && a.forward == b.forward &&
           a.right == b.right && a.up == b.up && a.halfWidth == b.halfWidth &&
           a.halfHeight == b.halfHeight && a.width == b.width && a.height == b.height;
}

}  // namespace

MeshLayer::MeshLayer(MeshSet meshes) : mMeshes(std::move(meshes))
{
    mProgram = gl::Program::graphics("mesh_raster.vert", "mesh_raster.frag", rasterDefines());
    glCreateVertexArrays(1, &mVao);
    glCreateFramebuffers(1, &mFbo);
    try {
        upload();
    } catch (...) {
        glDeleteVertexArrays(1, &mVao);
        glDeleteFramebuffers(1, &mFbo);
        throw;
    }
}

void MeshLayer::upload()
{
    std::vector<glm::vec3> positions, vertexNormals;
    std::vector<std::uint32_t> indices;
    std::vector<glm::vec4> normals;
    std::vector<Surface> surfaces;
    for (std::size_t k = 0; k < mMeshes.surfaces.size(); ++k) {
        const MeshSurface& s = mMeshes.surfaces[k];
        Surface g;
        g.firstIndex = indices.size();
        g.indexCount = s.triangles.size();
        g.firstFace = normals.size();
        g.color = glm::vec4(s.color, s.opacity);
        g.visible = k < mSurfaces.size() ? mSurfaces[k].visible : s.visible;
        const auto base = std::uint32_t(positions.size());
        positions.insert(positions.end(), s.positions.begin(), s.positions.end());
        vertexNormals.insert(vertexNormals.end(), s.vertexNormals.begin(), s.vertexNormals.end());
        vertexNormals.resize(positions.size());  // none computed: zero, the face normal is used
        for (std::uint32_t t : s.triangles) indices.push_back(base + t);
        for (const glm::vec3& n : s.faceNormals) normals.emplace_back(n, 0.0f);
        surfaces.push_back(g);
    }
    mSurfaces = std::move(surfaces);
    mVertices = gl::Buffer::create(positions.size() * sizeof(glm::vec3), positions.data());
    mVertexNormals = gl::Buffer::create(vertexNormals.size() * sizeof(glm::vec3), vertexNormals.data());
    mIndices = gl::Buffer::create(indices.size() * sizeof(std::uint32_t), indices.data());
    mFaceNormals = gl::Buffer::create(normals.size() * sizeof(glm::vec4), normals.data());
    glVertexArrayVertexBuffer(mVao, 0, mVertices.name(), 0, sizeof(glm::vec3));
    glVertexArrayElementBuffer(mVao, mIndices.name());
    glEnableVertexArrayAttrib(mVao, 0);
    glVertexArrayAttribFormat(mVao, 0, 3, GL_FLOAT, GL_FALSE, 0);
    glVertexArrayAttribBinding(mVao, 0, 0);
    glVertexArrayVertexBuffer(mVao, 1, mVertexNormals.name(), 0, sizeof(glm::vec3));
    glEnableVertexArrayAttrib(mVao, 1);
    glVertexArrayAttribFormat(mVao, 1, 3, GL_FLOAT, GL_FALSE, 0);
    glVertexArrayAttribBinding(mVao, 1, 1);
    gl::checkErrors("mesh upload");
    mDirty = true;
}

MeshLayer::~MeshLayer()
{
    glDeleteVertexArrays(1, &mVao);
    glDeleteFramebuffers(1, &mFbo);
    glDeleteRenderbuffers(1, &mDepth);
    glDeleteTextures(3, mTextures);
}

void MeshLayer::resize(int width, int height)
{
    glDeleteTextures(3, mTextures);
    glDeleteRenderbuffers(1, &mDepth);
    glCreateTextures(GL_TEXTURE_2D, 3, mTextures);
    for (int k = 0; k < 3; ++k) {
        glTextureStorage2D(mTextures[k], 1, GL_RGBA32F, width, height);
        glTextureParameteri(mTextures[k], GL_TEXTURE_MIN_FILTER, GL_NEAREST);
        glTextureParameteri(mTextures[k], GL_TEXTURE_MAG_FILTER, GL_NEAREST);
        glNamedFramebufferTexture(mFbo, GLenum(GL_COLOR_ATTACHMENT0 + k), mTextures[k], 0);
    }
    glCreateRenderbuffers(1, &mDepth);
    glNamedRenderbufferStorage(mDepth, GL_DEPTH_COMPONENT32F, width, height);
    glNamedFramebufferRenderbuffer(mFbo, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, mDepth);
    const GLenum buffers[3] = {GL_COLOR_ATTACHMENT0, GL_COLOR_ATTACHMENT1, GL_COLOR_ATTACHMENT2};
    glNamedFramebufferDrawBuffers(mFbo, 3, buffers);
    if (glCheckNamedFramebufferStatus(mFbo, GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE)
        throw GlError("the mesh layer's framebuffer of " + std::to_string(width) + "x" +
                      std::to_string(height) + " is incomplete");
    mWidth = width;
    mHeight = height;
}

void MeshLayer::setVisible(std::size_t surface, bool visible)
{
    Surface& s = mSurfaces.at(surface);
    if (s.visible != visible) mDirty = true;
    s.visible = visible;
}

void MeshLayer::render(const gl::Buffer& params, const CameraFrame& frame)
{
    if (!mDirty && sameFrame(frame, mLastFrame)) return;
    const auto t0 = Clock::now();
    // Footprint level of detail: another camera may want other fragments.
    if (mMeshes.select(frame)) upload();
    if (frame.width != mWidth || frame.height != mHeight) resize(frame.width, frame.height);
    GLint previousFbo = 0, viewport[4];
    glGetIntegerv(GL_DRAW_FRAMEBUFFER_BINDING, &previousFbo);
    glGetIntegerv(GL_VIEWPORT, viewport);
    glBindFramebuffer(GL_DRAW_FRAMEBUFFER, mFbo);
    glViewport(0, 0, mWidth, mHeight);
    const float zero[4] = {0, 0, 0, 0};
    for (int k = 0; k < 3; ++k) glClearNamedFramebufferfv(mFbo, GL_COLOR, k, zero);
    const float far = 1;
    glClearNamedFramebufferfv(mFbo, GL_DEPTH, 0, &far);
    glEnable(GL_DEPTH_TEST);
    glDepthFunc(GL_LESS);
    glDisable(GL_CULL_FACE);
    glDisable(GL_BLEND);
    mProgram.use();
    params.bindBase(GL_UNIFORM_BUFFER, 0);
    mFaceNormals.bindBase(GL_SHADER_STORAGE_BUFFER, 0);
    glBindVertexArray(mVao);
    mTrianglesDrawn = 0;
    for (const Surface& s : mSurfaces) {
        if (!s.visible || s.indexCount == 0) continue;
        mTrianglesDrawn += s.indexCount / 3;
        glUniform1ui(0, GLuint(s.firstFace));
        glUniform4f(1, s.color.r, s.color.g, s.color.b, s.color.a);
        glDrawElements(GL_TRIANGLES, GLsizei(s.indexCount), GL_UNSIGNED_INT,
                       reinterpret_cast<const void*>(s.firstIndex * sizeof(std::uint32_t)));
    }
    glBindVertexArray(0);
    glDisable(GL_DEPTH_TEST);
    glBindFramebuffer(GL_DRAW_FRAMEBUFFER, GLuint(previousFbo));
    glViewport(viewport[0], viewport[1], viewport[2], viewport[3]);
    gl::checkErrors("mesh pass");
    glFinish();  // the pass's time is its own, not the ray caster's
    mSeconds += secondsSince(t0);
    mLastFrame = frame;
    mDirty = false;
    ++mPasses;
}

void MeshLayer::bind() const
{
    for (int k = 0; k < 3; ++k) glBindTextureUnit(GLuint(5 + k), mTextures[k]);
}

}  // namespace brickcast
