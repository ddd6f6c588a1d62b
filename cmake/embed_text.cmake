# Embeds a text file into C++ as a byte array behind a function returning a
# std::string_view (for files that must ship inside the binary, such as the
# OpenAPI document). Run as a build step:
#   cmake -DINPUT=file -DOUTPUT=file.cpp -DHEADER=ns/header.h
#         -DNAMESPACE=a::b -DFUNCTION=name -P embed_text.cmake
# A byte array rather than a raw string literal: the text may hold any
# delimiter, and compilers cap the length of string literals.
foreach(var INPUT OUTPUT HEADER NAMESPACE FUNCTION)
  if(NOT DEFINED ${var})
    message(FATAL_ERROR "embed_text.cmake: -D${var}=... is required")
  endif()
endforeach()

file(READ "${INPUT}" hex HEX)
string(REGEX REPLACE "([0-9a-f][0-9a-f])" "0x\\1," bytes "${hex}")
string(REGEX REPLACE "((0x[0-9a-f][0-9a-f],){16})" "\\1\n" bytes "${bytes}")
get_filename_component(input_name "${INPUT}" NAME)

file(WRITE "${OUTPUT}.tmp"
"// Generated from ${input_name} by cmake/embed_text.cmake; do not edit.
#include \"${HEADER}\"

namespace ${NAMESPACE} {

namespace {
constexpr unsigned char kText[] = {
${bytes}0x00};
}  // namespace

std::string_view ${FUNCTION}() {
  return {reinterpret_cast<const char*>(kText), sizeof(kText) - 1};
}

}  // namespace ${NAMESPACE}
")
# Only a changed text touches the output, so nothing recompiles needlessly.
file(COPY_FILE "${OUTPUT}.tmp" "${OUTPUT}" ONLY_IF_DIFFERENT)
file(REMOVE "${OUTPUT}.tmp")
