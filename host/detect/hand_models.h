#pragma once
// The networks' interface lives with the graphs that implement it (model/detector/).
#include "model/detector/hand_models.h"
