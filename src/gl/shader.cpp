// SPDX-License-Identifier: MIT
#include "gl/shader.h"

#include "core/error.h"
#include "gl/embedded_shaders.h"

#include <algorithm>
#include <filesystem>

#include <cstdlib>
#include <fstream>
#include <regex>
#include <sstream>

namespace brickcast::gl {

namespace {

/// Shader @p name: from the folder @p dir, or embedded where @p dir is empty.
std::string readShader(const std::string& dir, const std::string& name, const std::string& includedFrom)
{
    const std::string from = includedFrom.empty() ? "" : " (included from " + includedFrom + ")";
    if (dir.empty()) {
        for (const EmbeddedShader& e : embeddedShaders())
            if (name == e.name) return e.text;
        throw IoError("shaders/" + name + ": no such shader in this binary" + from);
    }
    const std::string path = dir + "/" + name;
    std::ifstream in(path, std::ios::binary);
    if (!in) throw IoError(path + ": cannot open shader file" + from);
    std::ostringstream s;
    s << in.rdbuf();
    return s.str();
}

struct Assembler {
    std::string dir;
    std::vector<std::string> files;
    std::vector<std::string> stack;

    std::string where(const std::string& name) const { return (dir.empty() ? "shaders" : dir) + "/" + name; }
    int fileId(const std::string& name)
    {
        for (std::size_t i = 0; i < files.size(); ++i)
            if (files[i] == name) return int(i);
        files.push_back(name);
        return int(files.size() - 1);
    }

    // Appends @p name's text to @p out with includes expanded; @p top receives defines after
    // #version.
    void append(const std::string& name, const std::string& includedFrom,
                const std::vector<Define>* defines, std::string& out)
    {
        for (const auto& s : stack)
            if (s == name)
                throw FormatError(where(name) + ": recursive #include (from " + includedFrom + ")");
        stack.push_back(name);
        int id = fileId(name);
        std::istringstream in(readShader(dir, name, includedFrom));
        static const std::regex includeRe(R"(^\s*#\s*include\s+\"([^\"]+)\"\s*$)");
        std::string line;
        int lineNo = 0;
        bool sawVersion = defines == nullptr;
        if (defines == nullptr) out += "#line 1 " + std::to_string(id) + "\n";
        while (std::getline(in, line)) {
            ++lineNo;
            std::smatch m;
            if (!sawVersion && line.rfind("#version", 0) == 0) {
                out += line + "\n";
                for (const auto& d : *defines) out += "#define " + d.first + " " + d.second + "\n";
                out += "#line " + std::to_string(lineNo + 1) + " " + std::to_string(id) + "\n";
                sawVersion = true;
            } else if (std::regex_match(line, m, includeRe)) {
                append(m[1].str(), name + ":" + std::to_string(lineNo), nullptr, out);
                out += "#line " + std::to_string(lineNo + 1) + " " + std::to_string(id) + "\n";
            } else {
                out += line + "\n";
            }
        }
        if (!sawVersion) throw FormatError(where(name) + ": no #version line");
        stack.pop_back();
    }
};

}  // namespace

std::string shaderDirectory()
{
    const char* env = std::getenv("BRICKCAST_SHADER_DIR");
    return env && *env ? env : "";
}

std::vector<std::pair<std::string, std::string>> shaderFiles()
{
    std::vector<std::pair<std::string, std::string>> out;
    const std::string dir = shaderDirectory();
    if (dir.empty()) {
        for (const EmbeddedShader& e : embeddedShaders()) out.emplace_back(e.name, e.text);
    } else {
        std::error_code ec;
        for (const auto& e : std::filesystem::directory_iterator(dir, ec))
            if (e.is_regular_file())
                out.emplace_back(e.path().filename().string(), readShader(dir, e.path().filename().string(), ""));
        if (ec) throw IoError(dir + ": cannot list the shader folder (" + ec.message() + ")");
    }
    std::sort(out.begin(), out.end());
    return out;
}

ShaderSource ShaderSource::load(const std::string& file, const std::vector<Define>& defines)
{
    Assembler a;
    a.dir = shaderDirectory();
    ShaderSource src;
    a.append(file, "", &defines, src.text);
    src.files = a.files;
    return src;
}

std::string ShaderSource::mapLog(const std::string& log) const
{
    // Mesa: "0:12(3): error: ..."; others: "ERROR: 0:12: ...". Map the source-string number.
    static const std::regex re(R"((\d+):(\d+)(\(\d+\))?:)");
    std::string out;
    std::istringstream in(log);
    std::string line;
    while (std::getline(in, line)) {
        std::smatch m;
        if (std::regex_search(line, m, re)) {
            std::size_t id = std::stoul(m[1].str());
            if (id < files.size())
                line = m.prefix().str() + "shaders/" + files[id] + ":" + m[2].str() + m[3].str() +
                       ":" + m.suffix().str();
        }
        out += line + "\n";
    }
    return out;
}

Program::~Program()
{
    if (mName) glDeleteProgram(mName);
}

Program& Program::operator=(Program&& o) noexcept
{
    if (this != &o) {
        if (mName) glDeleteProgram(mName);
        mName = std::exchange(o.mName, 0);
    }
    return *this;
}

namespace {

/// Compiles one stage of @p file. @throw GlError naming the file and line of the first error.
GLuint compileStage(GLenum stage, const std::string& file, const std::vector<Define>& defines,
                    ShaderSource& src)
{
    src = ShaderSource::load(file, defines);
    GLuint shader = glCreateShader(stage);
    const char* text = src.text.c_str();
    glShaderSource(shader, 1, &text, nullptr);
    glCompileShader(shader);
    GLint ok = 0;
    glGetShaderiv(shader, GL_COMPILE_STATUS, &ok);
    if (!ok) {
        GLint len = 0;
        glGetShaderiv(shader, GL_INFO_LOG_LENGTH, &len);
        std::string log(std::size_t(len > 0 ? len : 1), '\0');
        glGetShaderInfoLog(shader, len, nullptr, log.data());
        glDeleteShader(shader);
        std::string mapped = src.mapLog(log.c_str());
        std::string first = mapped.substr(0, mapped.find('\n'));
        throw GlError("shader compile failed: " + first + "\ndriver log:\n" + mapped);
    }
    return shader;
}

/// Links @p shaders (deleting them). @throw GlError naming @p files with the driver's log.
GLuint link(const std::vector<GLuint>& shaders, const std::string& files, const ShaderSource& src)
{
    GLuint program = glCreateProgram();
    for (GLuint s : shaders) glAttachShader(program, s);
    glLinkProgram(program);
    for (GLuint s : shaders) glDeleteShader(s);
    GLint ok = 0;
    glGetProgramiv(program, GL_LINK_STATUS, &ok);
    if (!ok) {
        GLint len = 0;
        glGetProgramiv(program, GL_INFO_LOG_LENGTH, &len);
        std::string log(std::size_t(len > 0 ? len : 1), '\0');
        glGetProgramInfoLog(program, len, nullptr, log.data());
        glDeleteProgram(program);
        throw GlError("shader link failed: " + files + "\ndriver log:\n" + src.mapLog(log.c_str()));
    }
    return program;
}

}  // namespace

Program Program::compute(const std::string& file, const std::vector<Define>& defines)
{
    ShaderSource src;
    const GLuint shader = compileStage(GL_COMPUTE_SHADER, file, defines, src);
    return Program(link({shader}, "shaders/" + file, src));
}

Program Program::graphics(const std::string& vertexFile, const std::string& fragmentFile,
                          const std::vector<Define>& defines)
{
    ShaderSource vsrc, fsrc;
    const GLuint vs = compileStage(GL_VERTEX_SHADER, vertexFile, defines, vsrc);
    GLuint fs = 0;
    try {
        fs = compileStage(GL_FRAGMENT_SHADER, fragmentFile, defines, fsrc);
    } catch (...) {
        glDeleteShader(vs);
        throw;
    }
    return Program(link({vs, fs}, "shaders/" + vertexFile + " and shaders/" + fragmentFile, fsrc));
}

}  // namespace brickcast::gl
