// The options every translation unit including <tiny_gltf.h> must agree on (see
// tinygltf_implementation.cpp). Include this before <tiny_gltf.h>.
#pragma once
#define TINYGLTF_NO_STB_IMAGE
#define TINYGLTF_NO_STB_IMAGE_WRITE
#define TINYGLTF_NO_EXTERNAL_IMAGE
