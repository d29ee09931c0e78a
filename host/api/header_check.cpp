// Compiled with no include folder but the library's own: api.h must stand alone, with standard
// headers only (its users have none of the project's dependencies).
#include "haptic_vk/api.h"

static_assert(sizeof(haptic_vk::RunOptions) > 0);
