# Turns a SlicerExecutionModel description (IN, a .xml file) into a C header (OUT) defining
# `static const char avm_slicer_xml_<NAME>[]`, with @AVM_VERSION@ replaced by VERSION.
# Run at build time: cmake -DIN=... -DOUT=... -DNAME=... -DVERSION=... -P embed_xml.cmake
file(READ "${IN}" text)
set(AVM_VERSION "${VERSION}")
string(CONFIGURE "${text}" text @ONLY)
file(WRITE "${OUT}.tmp" "${text}")
file(READ "${OUT}.tmp" hex HEX)
file(REMOVE "${OUT}.tmp")
string(REGEX REPLACE "([0-9a-f][0-9a-f])" "0x\\1," bytes "${hex}")
string(REGEX REPLACE "(0x..,0x..,0x..,0x..,0x..,0x..,0x..,0x..,0x..,0x..,0x..,0x..,0x..,0x..,0x..,0x..,)" "\\1\n  " bytes "${bytes}")
file(WRITE "${OUT}" "/* Generated from ${IN} by embed_xml.cmake; edit the .xml. */\n"
     "static const char avm_slicer_xml_${NAME}[] = {\n  ${bytes}0x00};\n")
