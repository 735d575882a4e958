#pragma once
// A dlopen'ed shared library that stays loaded for the life of the process:
// Mesa registers atexit handlers and thread-local state, and unloading it
// while a context may still exist crashes at exit.

#include <dlfcn.h>

#include <string>

#include "plots/error.h"

namespace imr::plots::detail {

class DynamicLibrary {
 public:
  // Throws PlotError naming the library and dlerror()'s reason.
  DynamicLibrary(const std::string& name, const std::string& what_for) : name_(name) {
    handle_ = ::dlopen(name.c_str(), RTLD_NOW | RTLD_LOCAL);
    if (!handle_) {
      const char* reason = ::dlerror();
      throw PlotError(what_for + " is unavailable: cannot load " + name + " (" +
                      (reason ? reason : "unknown reason") + ")");
    }
  }

  template <typename Function>
  Function symbol(const char* symbol_name) const {
    void* address = ::dlsym(handle_, symbol_name);
    if (!address)
      throw PlotError(name_ + " has no symbol " + symbol_name + "; is it the right library?");
    return reinterpret_cast<Function>(address);
  }

 private:
  std::string name_;
  void* handle_ = nullptr;
};

}  // namespace imr::plots::detail
