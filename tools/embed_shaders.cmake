# SPDX-License-Identifier: MIT
# Writes OUT, a C++ source holding every file of the shader folder DIR (name and text), so the
# brickcast binary carries its shaders (src/gl/shader.h). Run by the build whenever a shader
# changes: cmake -DDIR=shaders -DOUT=embedded_shaders.cpp -P embed_shaders.cmake
file(GLOB files LIST_DIRECTORIES false RELATIVE ${DIR} ${DIR}/*)
list(SORT files)
set(text "// Generated from shaders/ by tools/embed_shaders.cmake: do not edit.\n")
string(APPEND text "#include \"gl/embedded_shaders.h\"\n\nnamespace brickcast::gl {\n\n")
string(APPEND text "const std::vector<EmbeddedShader>& embeddedShaders()\n{\n")
string(APPEND text "    static const std::vector<EmbeddedShader> files = {\n")
foreach(f ${files})
    file(READ ${DIR}/${f} content)
    string(FIND "${content}" ")bc_shader\"" clash)
    if(NOT clash EQUAL -1)
        message(FATAL_ERROR "${DIR}/${f} holds the embedding's delimiter )bc_shader\"")
    endif()
    string(APPEND text "        {\"${f}\", R\"bc_shader(${content})bc_shader\"},\n")
endforeach()
string(APPEND text "    };\n    return files;\n}\n\n}  // namespace brickcast::gl\n")
file(WRITE ${OUT}.tmp "${text}")
file(COPY_FILE ${OUT}.tmp ${OUT} ONLY_IF_DIFFERENT)
file(REMOVE ${OUT}.tmp)
