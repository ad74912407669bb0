// SPDX-License-Identifier: MIT
#include "gl/objects.h"

#include "core/error.h"

#include <string>

namespace brickcast::gl {

void deleteBuffer(GLuint n)
{
    glDeleteBuffers(1, &n);
}

void deleteTexture(GLuint n)
{
    glDeleteTextures(1, &n);
}

Buffer Buffer::create(std::size_t bytes, const void* data, GLbitfield flags)
{
    GLuint n = 0;
    glCreateBuffers(1, &n);
    Buffer b(n, bytes);
    glNamedBufferStorage(n, GLsizeiptr(bytes ? bytes : 4), data, GL_DYNAMIC_STORAGE_BIT | flags);
    if (glGetError() != GL_NO_ERROR)
        throw GlError("cannot allocate a GPU buffer of " + std::to_string(bytes) + " bytes");
    return b;
}

void Buffer::upload(std::size_t offset, std::size_t bytes, const void* data)
{
    if (bytes) glNamedBufferSubData(name(), GLintptr(offset), GLsizeiptr(bytes), data);
}

const void* Buffer::mapForReading(std::size_t bytes) const
{
    const void* p = glMapNamedBufferRange(name(), 0, GLsizeiptr(bytes), GL_MAP_READ_BIT);
    if (!p) throw GlError("cannot map a GPU buffer of " + std::to_string(bytes) + " bytes for reading");
    return p;
}

void Buffer::download(std::size_t offset, std::size_t bytes, void* data) const
{
    if (bytes) glGetNamedBufferSubData(name(), GLintptr(offset), GLsizeiptr(bytes), data);
}

Texture3D Texture3D::create(GLenum internalFormat, int w, int h, int d, GLenum format, GLenum type,
                            const void* data)
{
    GLint maxSize = 0;
    glGetIntegerv(GL_MAX_3D_TEXTURE_SIZE, &maxSize);
    if (w > maxSize || h > maxSize || d > maxSize)
        throw GlError("volume " + std::to_string(w) + "x" + std::to_string(h) + "x" +
                      std::to_string(d) + " exceeds GL_MAX_3D_TEXTURE_SIZE " +
                      std::to_string(maxSize) + " (use a brick store for larger volumes)");
    GLuint n = 0;
    glCreateTextures(GL_TEXTURE_3D, 1, &n);
    Texture3D t(n);
    glTextureStorage3D(n, 1, internalFormat, w, h, d);
    glTextureParameteri(n, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
    glTextureParameteri(n, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
    glTextureParameteri(n, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
    glTextureParameteri(n, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
    glTextureParameteri(n, GL_TEXTURE_WRAP_R, GL_CLAMP_TO_EDGE);
    glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
    if (data) glTextureSubImage3D(n, 0, 0, 0, 0, w, h, d, format, type, data);
    if (glGetError() != GL_NO_ERROR)
        throw GlError("cannot allocate a " + std::to_string(w) + "x" + std::to_string(h) + "x" +
                      std::to_string(d) + " 3D texture");
    return t;
}

}  // namespace brickcast::gl
