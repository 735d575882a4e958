# `import imrobust` (README.md here): the commands in-process, on the same
# engine library as the executable (compiled position-independent for it).
# NO_EXTRAS: no link-time optimization (one translation unit of glue: it
# buys nothing and serializes the link); hidden visibility as pybind11 wants.
pybind11_add_module(imrobust_python MODULE NO_EXTRAS module.cpp)
set_target_properties(imrobust_python PROPERTIES OUTPUT_NAME imrobust CXX_VISIBILITY_PRESET hidden
                                                 VISIBILITY_INLINES_HIDDEN ON)
target_link_libraries(imrobust_python PRIVATE imrobust_engine)
target_compile_definitions(imrobust_python PRIVATE IMROBUST_VERSION="${PROJECT_VERSION}")
# Debian's interpreter looks in <prefix>/lib/python3/dist-packages for
# /usr/local (and /usr); another prefix goes on PYTHONPATH.
install(TARGETS imrobust_python LIBRARY DESTINATION lib/python3/dist-packages)
