// SPDX-License-Identifier: MIT
// RAII owners of GL names. Factories create complete objects or throw; moved-from objects own
// nothing.
#pragma once

#include "gl/gl.h"

#include <cstddef>
#include <utility>

namespace brickcast::gl {

/// A GL name with a deleter; the base of the typed owners below.
template <void (*Delete)(GLuint)>
class Name {
public:
    Name() = default;
    explicit Name(GLuint n) : mName(n) {}
    ~Name() { reset(); }
    Name(Name&& o) noexcept : mName(std::exchange(o.mName, 0)) {}
    Name& operator=(Name&& o) noexcept
    {
        if (this != &o) {
            reset();
            mName = std::exchange(o.mName, 0);
        }
        return *this;
    }
    Name(const Name&) = delete;
    Name& operator=(const Name&) = delete;

    GLuint name() const { return mName; }
    explicit operator bool() const { return mName != 0; }

private:
    void reset()
    {
        if (mName) Delete(mName);
        mName = 0;
    }
    GLuint mName = 0;
};

void deleteBuffer(GLuint n);
void deleteTexture(GLuint n);

/// An immutable-size buffer object (glNamedBufferStorage, dynamic storage).
class Buffer : public Name<deleteBuffer> {
public:
    Buffer() = default;
    /// @p flags: storage flags beside GL_DYNAMIC_STORAGE_BIT (GL_MAP_READ_BIT for readMapped()).
    /// @throw GlError if the storage cannot be allocated.
    static Buffer create(std::size_t bytes, const void* data = nullptr, GLbitfield flags = 0);
    std::size_t size() const { return mSize; }
    void upload(std::size_t offset, std::size_t bytes, const void* data);
    void download(std::size_t offset, std::size_t bytes, void* data) const;
    /// The first @p bytes (> 0) mapped for reading, until unmap(), of a buffer made with
    /// GL_MAP_READ_BIT: no copy into fresh host memory, whose first touch costs more than the copy
    /// on some virtual machines. @throw GlError if it cannot be mapped.
    const void* mapForReading(std::size_t bytes) const;
    void unmap() const { glUnmapNamedBuffer(name()); }
    void bindBase(GLenum target, GLuint index) const { glBindBufferBase(target, index, name()); }

private:
    Buffer(GLuint n, std::size_t size) : Name(n), mSize(size) {}
    std::size_t mSize = 0;
};

/// A 3D texture with one level, linear filtering and clamp-to-edge addressing.
class Texture3D : public Name<deleteTexture> {
public:
    Texture3D() = default;
    /// @param internalFormat GL_R8, GL_R16 or GL_R32F; @param format/type of @p data.
    /// @throw GlError if the size exceeds GL_MAX_3D_TEXTURE_SIZE or allocation fails.
    static Texture3D create(GLenum internalFormat, int w, int h, int d, GLenum format, GLenum type,
                            const void* data);

private:
    explicit Texture3D(GLuint n) : Name(n) {}
};

}  // namespace brickcast::gl
