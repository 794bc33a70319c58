// The C functions every coopid kernel exports for its Pinocchio model, read by
// coopid.native.kernel.bind_model_functions: <prefix>_load (a model from its text
// serialisation), <prefix>_free and <prefix>_dims (nq, nv, njoints, frames). A kernel writes
// COOPID_MODEL_SHIMS(<prefix>) once, at namespace scope; its cache key covers this file
// (coopid.native.toolchain.recipe).
#pragma once

#include <pinocchio/multibody.hpp>
#include <pinocchio/serialization.hpp>

#include <cstring>
#include <exception>
#include <string>

namespace coopid_native {

// Copies `what` into the caller's buffer `err` of `errlen` bytes, truncated and terminated.
inline void copy_error(char* err, int errlen, const char* what) {
  if (err == nullptr || errlen <= 0) return;
  std::strncpy(err, what, static_cast<size_t>(errlen - 1));
  err[errlen - 1] = 0;
}

inline void* model_load(const char* text, long len, char* err, int errlen) {
  try {
    auto* model = new pinocchio::Model();
    model->loadFromString(std::string(text, static_cast<size_t>(len)));
    return model;
  } catch (const std::exception& e) {
    copy_error(err, errlen, e.what());
    return nullptr;
  }
}

inline void model_free(void* model) { delete static_cast<pinocchio::Model*>(model); }

inline int model_dims(const void* model, int* out) {
  const auto* m = static_cast<const pinocchio::Model*>(model);
  out[0] = m->nq;
  out[1] = m->nv;
  out[2] = m->njoints;
  out[3] = static_cast<int>(m->frames.size());
  return 0;
}

}  // namespace coopid_native

#define COOPID_MODEL_SHIMS(prefix)                                                        \
  extern "C" {                                                                            \
  void* prefix##_load(const char* text, long len, char* err, int errlen) {                \
    return coopid_native::model_load(text, len, err, errlen);                             \
  }                                                                                       \
  void prefix##_free(void* model) { coopid_native::model_free(model); }                   \
  int prefix##_dims(const void* model, int* out) { return coopid_native::model_dims(model, out); } \
  }
