#include "full_frame.vert"
// The old name of full_frame.vert, kept while render/compositor.cpp still loads it.
