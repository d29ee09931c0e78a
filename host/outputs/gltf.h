#pragma once
// tinygltf as Debian ships it: a shared library that already holds the implementation (so no
// TINYGLTF_IMPLEMENTATION anywhere here). We never read or write images, so the stb image
// headers (not installed with it) stay out; the class layout does not depend on these macros.
#define TINYGLTF_NO_STB_IMAGE
#define TINYGLTF_NO_STB_IMAGE_WRITE
#define TINYGLTF_NO_EXTERNAL_IMAGE
#include <tiny_gltf.h>
