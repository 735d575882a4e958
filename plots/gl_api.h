#pragma once
// The GL entry points plots/ uses, loaded through the context's own
// GetProcAddress. Calling through libGL instead would dispatch to whatever
// GLX thinks is current, not to the OSMesa or EGL context.

#include <GL/glcorearb.h>

#include "plots/gl_context.h"

namespace imr::plots::detail {

#define IMROBUST_GL_FUNCTIONS(X)                                          \
  X(PFNGLGETSTRINGPROC, GetString)                                        \
  X(PFNGLGETINTEGERVPROC, GetIntegerv)                                    \
  X(PFNGLGETERRORPROC, GetError)                                          \
  X(PFNGLVIEWPORTPROC, Viewport)                                          \
  X(PFNGLCLEARCOLORPROC, ClearColor)                                      \
  X(PFNGLCLEARPROC, Clear)                                                \
  X(PFNGLENABLEPROC, Enable)                                              \
  X(PFNGLDISABLEPROC, Disable)                                            \
  X(PFNGLBLENDFUNCSEPARATEPROC, BlendFuncSeparate)                        \
  X(PFNGLBLENDEQUATIONPROC, BlendEquation)                                \
  X(PFNGLSCISSORPROC, Scissor)                                            \
  X(PFNGLFINISHPROC, Finish)                                              \
  X(PFNGLPIXELSTOREIPROC, PixelStorei)                                    \
  X(PFNGLREADPIXELSPROC, ReadPixels)                                      \
  X(PFNGLREADBUFFERPROC, ReadBuffer)                                      \
  X(PFNGLGENFRAMEBUFFERSPROC, GenFramebuffers)                            \
  X(PFNGLDELETEFRAMEBUFFERSPROC, DeleteFramebuffers)                      \
  X(PFNGLBINDFRAMEBUFFERPROC, BindFramebuffer)                            \
  X(PFNGLFRAMEBUFFERRENDERBUFFERPROC, FramebufferRenderbuffer)            \
  X(PFNGLFRAMEBUFFERTEXTURE2DPROC, FramebufferTexture2D)                  \
  X(PFNGLCHECKFRAMEBUFFERSTATUSPROC, CheckFramebufferStatus)              \
  X(PFNGLBLITFRAMEBUFFERPROC, BlitFramebuffer)                            \
  X(PFNGLGENRENDERBUFFERSPROC, GenRenderbuffers)                          \
  X(PFNGLDELETERENDERBUFFERSPROC, DeleteRenderbuffers)                    \
  X(PFNGLBINDRENDERBUFFERPROC, BindRenderbuffer)                          \
  X(PFNGLRENDERBUFFERSTORAGEPROC, RenderbufferStorage)                    \
  X(PFNGLRENDERBUFFERSTORAGEMULTISAMPLEPROC, RenderbufferStorageMultisample) \
  X(PFNGLCREATESHADERPROC, CreateShader)                                  \
  X(PFNGLSHADERSOURCEPROC, ShaderSource)                                  \
  X(PFNGLCOMPILESHADERPROC, CompileShader)                                \
  X(PFNGLGETSHADERIVPROC, GetShaderiv)                                    \
  X(PFNGLGETSHADERINFOLOGPROC, GetShaderInfoLog)                          \
  X(PFNGLDELETESHADERPROC, DeleteShader)                                  \
  X(PFNGLCREATEPROGRAMPROC, CreateProgram)                                \
  X(PFNGLATTACHSHADERPROC, AttachShader)                                  \
  X(PFNGLBINDATTRIBLOCATIONPROC, BindAttribLocation)                      \
  X(PFNGLLINKPROGRAMPROC, LinkProgram)                                    \
  X(PFNGLGETPROGRAMIVPROC, GetProgramiv)                                  \
  X(PFNGLGETPROGRAMINFOLOGPROC, GetProgramInfoLog)                        \
  X(PFNGLDELETEPROGRAMPROC, DeleteProgram)                                \
  X(PFNGLUSEPROGRAMPROC, UseProgram)                                      \
  X(PFNGLGETUNIFORMLOCATIONPROC, GetUniformLocation)                      \
  X(PFNGLUNIFORM1IPROC, Uniform1i)                                        \
  X(PFNGLUNIFORM2FPROC, Uniform2f)                                        \
  X(PFNGLUNIFORM4FPROC, Uniform4f)                                        \
  X(PFNGLGENVERTEXARRAYSPROC, GenVertexArrays)                            \
  X(PFNGLDELETEVERTEXARRAYSPROC, DeleteVertexArrays)                      \
  X(PFNGLBINDVERTEXARRAYPROC, BindVertexArray)                            \
  X(PFNGLGENBUFFERSPROC, GenBuffers)                                      \
  X(PFNGLDELETEBUFFERSPROC, DeleteBuffers)                                \
  X(PFNGLBINDBUFFERPROC, BindBuffer)                                      \
  X(PFNGLBUFFERDATAPROC, BufferData)                                      \
  X(PFNGLVERTEXATTRIBPOINTERPROC, VertexAttribPointer)                    \
  X(PFNGLENABLEVERTEXATTRIBARRAYPROC, EnableVertexAttribArray)            \
  X(PFNGLDISABLEVERTEXATTRIBARRAYPROC, DisableVertexAttribArray)          \
  X(PFNGLDRAWARRAYSPROC, DrawArrays)                                      \
  X(PFNGLGENTEXTURESPROC, GenTextures)                                    \
  X(PFNGLDELETETEXTURESPROC, DeleteTextures)                              \
  X(PFNGLBINDTEXTUREPROC, BindTexture)                                    \
  X(PFNGLACTIVETEXTUREPROC, ActiveTexture)                                \
  X(PFNGLTEXIMAGE2DPROC, TexImage2D)                                      \
  X(PFNGLTEXPARAMETERIPROC, TexParameteri)

struct GlApi {
#define IMROBUST_DECLARE_GL(type, name) type name = nullptr;
  IMROBUST_GL_FUNCTIONS(IMROBUST_DECLARE_GL)
#undef IMROBUST_DECLARE_GL

  // Throws PlotError naming the first missing entry point.
  void load(GlContext& context);
};

}  // namespace imr::plots::detail
