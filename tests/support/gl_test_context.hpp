#pragma once
// GL tests need a context. Here (CPU machines) that is llvmpipe through EGL surfaceless; on a
// GPU machine the EGL device platform. Under CI=true a test that cannot get one fails; elsewhere
// it is skipped with the reason.

#include <cstdlib>
#include <memory>
#include <string>

#include <gtest/gtest.h>

#include "roadlux/visual_server/gl_context.hpp"

namespace roadlux::testing {

inline std::unique_ptr<visual_server::GlContext> gl_context_or_skip(int w, int h, bool* skipped) {
  auto made = visual_server::create_headless_context(w, h);
  *skipped = false;
  std::unique_ptr<visual_server::GlContext> ctx;
  if (made) {
    ctx = std::move(*made);
  } else {
    const char* ci = std::getenv("CI");
    if (ci && std::string(ci) == "true") {
      ADD_FAILURE() << "CI=true and no GL context: " << made.message();
    } else {
      *skipped = true;
    }
  }
  return ctx;
}

}  // namespace roadlux::testing

#define ROADLUX_REQUIRE_GL(ctx, w, h)                                              \
  bool roadlux_skipped_ = false;                                                   \
  auto ctx = ::roadlux::testing::gl_context_or_skip((w), (h), &roadlux_skipped_); \
  if (roadlux_skipped_) GTEST_SKIP() << "no headless GL context (not CI)";         \
  ASSERT_TRUE(ctx)
