#include "config/wall_geometry.h"
