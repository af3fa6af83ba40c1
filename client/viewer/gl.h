// OpenGL 3.3 core declarations for the viewer. Functions come from glvnd's libOpenGL, which
// dispatches to the current context whichever API made it (GLX in the window, EGL headless),
// so no loader is needed.
#pragma once

#ifndef GL_GLEXT_PROTOTYPES
#define GL_GLEXT_PROTOTYPES 1
#endif
#include <GL/gl.h>
#include <GL/glext.h>
