// A headless OpenGL 3.3 core context: EGL on Mesa's surfaceless platform (no display, no
// window; llvmpipe when there is no GPU). Rendering goes to the renderer's offscreen framebuffer.
#pragma once

#include <memory>

#include "common/status.h"

namespace deform::view {

class HeadlessContext {
 public:
  /// Creates the context and makes it current on this thread. Errors: Unavailable (no EGL
  /// surfaceless platform or no OpenGL 3.3 core), naming the EGL error.
  static Result<std::unique_ptr<HeadlessContext>> create();
  ~HeadlessContext();
  HeadlessContext(const HeadlessContext&) = delete;
  HeadlessContext& operator=(const HeadlessContext&) = delete;

 private:
  HeadlessContext() = default;
  void* display_ = nullptr;
  void* context_ = nullptr;
};

}  // namespace deform::view
