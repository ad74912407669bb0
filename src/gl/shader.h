// SPDX-License-Identifier: MIT
// Shaders are files in shaders/, embedded in the binary when it is built (gl/embedded_shaders.h);
// $BRICKCAST_SHADER_DIR names a folder to read them from instead (a developer's edits without a
// rebuild, tests of broken shaders). A source is assembled from its file with #include "name"
// resolved recursively and #defines injected right after #version; #line directives keep driver
// messages pointing at the real files, and compile errors are reported as "file:line: message".
#pragma once

#include "gl/gl.h"

#include <string>
#include <utility>
#include <vector>

namespace brickcast::gl {

/// A (name, value) pair injected as "#define name value".
using Define = std::pair<std::string, std::string>;

/// $BRICKCAST_SHADER_DIR when set (shaders are read from that folder), else empty (the embedded
/// shaders).
std::string shaderDirectory();

/// The shaders in use, (name, text) sorted by name: the embedded ones, or the files of
/// shaderDirectory(). @throw IoError when that folder cannot be read.
std::vector<std::pair<std::string, std::string>> shaderFiles();

/// A shader source assembled from files; kept so compile errors can name file and line.
struct ShaderSource {
    std::string text;
    std::vector<std::string> files;  ///< index = GLSL source-string number used in #line

    /// Reads @p file from shaderDirectory(), resolves includes, injects @p defines.
    /// @throw IoError for a missing file (naming the including file and line), FormatError for a
    /// missing #version or a recursive include.
    static ShaderSource load(const std::string& file, const std::vector<Define>& defines);

    /// Turns a driver log ("0:12(3): error: ...") into "file:12(3): error: ...".
    std::string mapLog(const std::string& log) const;
};

/// A linked program; RAII over the GL name.
class Program {
public:
    Program() = default;
    ~Program();
    Program(Program&& o) noexcept : mName(std::exchange(o.mName, 0)) {}
    Program& operator=(Program&& o) noexcept;
    Program(const Program&) = delete;
    Program& operator=(const Program&) = delete;

    /// Compiles and links one compute shader. @throw GlError with the file, line and driver log.
    static Program compute(const std::string& file, const std::vector<Define>& defines);
    /// Compiles and links a vertex and a fragment shader. @throw GlError as compute().
    static Program graphics(const std::string& vertexFile, const std::string& fragmentFile,
                            const std::vector<Define>& defines);

    GLuint name() const { return mName; }
    void use() const { glUseProgram(mName); }

private:
    explicit Program(GLuint name) : mName(name) {}
    GLuint mName = 0;
};

}  // namespace brickcast::gl
