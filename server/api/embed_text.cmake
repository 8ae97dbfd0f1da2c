# cmake -DINPUT=file -DOUTPUT=file.cpp -P embed_text.cmake: the file's text as a C string
# (kMembraneOpenApiYaml), written as hex bytes so that no character of it needs escaping.
file(READ ${INPUT} content HEX)
string(REGEX REPLACE "([0-9a-f][0-9a-f])" "0x\\1," bytes "${content}")
file(WRITE ${OUTPUT}
  "// Generated from ${INPUT} by embed_text.cmake; do not edit.\n"
  "static const char kBytes[] = {${bytes} 0x00};\n"
  "extern const char* const kMembraneOpenApiYaml;\n"
  "const char* const kMembraneOpenApiYaml = kBytes;\n")
