// The one place that includes the OpenGL headers: core profile entry points,
// linked through libglvnd's libOpenGL so the same calls serve EGL and GLX contexts.
#pragma once

#include <GL/glcorearb.h>
