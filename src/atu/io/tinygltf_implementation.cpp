// tinygltf's implementation, compiled here rather than linked from Debian's libtinygltf.so:
// that library's build options (filesystem callbacks, JSON backend) decide the layout of
// its classes, and a mismatch with the header leaves its file callbacks unset. Images are
// never embedded by atu, so the stb image code stays out (image_io owns stb).
#define TINYGLTF_IMPLEMENTATION
#include "atu/io/tinygltf_config.h"
#include <tiny_gltf.h>
