# What kind of LibTorch this build found, and the adjustments it needs.
#
# Debian's LibTorch 1.13 (CPU) lives in /usr. A LibTorch from PyPI's `torch`
# wheel (scripts/setup_lt2.sh) lives in site-packages/torch and ships, in its
# own include folder, the headers of the libraries it bundles: fmt 12,
# protobuf, oneDNN. Debian's spdlog is compiled against libfmt 9 and libonnx
# against Debian's protobuf, so those headers must win, while LibTorch's own
# (ATen, c10, torch) must win over Debian's libtorch-dev 1.13 in /usr/include:
# the build uses a copy of LibTorch's include folder without the bundled ones.
#
# Sets OMNIDIST_TORCH_CUDA (LibTorch built with CUDA: the CUDA code paths are
# compiled and picked at run time) and OMNIDIST_TORCH_NCCL (its c10d has the
# NCCL process group: USE_C10D_NCCL for src/engine/distributed.cpp).
set(OMNIDIST_TORCH_CUDA OFF)
if(TARGET torch_cuda OR TORCH_CUDA_LIBRARIES)
  set(OMNIDIST_TORCH_CUDA ON)
endif()
get_filename_component(_od_torch_prefix "${TORCH_INSTALL_PREFIX}" ABSOLUTE)
set(OMNIDIST_TORCH_NCCL OFF)
if(OMNIDIST_TORCH_CUDA AND EXISTS "${_od_torch_prefix}/include/torch/csrc/distributed/c10d/ProcessGroupNCCL.hpp")
  set(OMNIDIST_TORCH_NCCL ON)
endif()

if(NOT _od_torch_prefix STREQUAL "/usr")
  # TorchConfig finds libtorch/libc10 with find_library, which looks in /usr/lib
  # first: with Debian's libtorch-dev installed too it would mix the two.
  foreach(lib TORCH_LIBRARY c10_LIBRARY)
    get_filename_component(_od_lib "${${lib}}" ABSOLUTE)
    if(${lib} AND NOT _od_lib MATCHES "^${_od_torch_prefix}/")
      message(FATAL_ERROR "${lib} is ${${lib}}, not the LibTorch of ${_od_torch_prefix}: configure with "
                          "-DCMAKE_LIBRARY_PATH=${_od_torch_prefix}/lib (scripts/setup.sh does)")
    endif()
  endforeach()
  # A copy of LibTorch's include folder without the bundled libraries'
  # headers (links, made at configure time), in place of the folder itself.
  set(_od_shadow "${PROJECT_BINARY_DIR}/torch-include")
  file(REMOVE_RECURSE "${_od_shadow}")
  file(MAKE_DIRECTORY "${_od_shadow}")
  file(GLOB _od_entries RELATIVE "${_od_torch_prefix}/include" "${_od_torch_prefix}/include/*")
  foreach(e IN LISTS _od_entries)
    if(NOT e MATCHES "^(fmt|google|oneapi|dnnl.*|pybind11)$")
      file(CREATE_LINK "${_od_torch_prefix}/include/${e}" "${_od_shadow}/${e}" SYMBOLIC)
    endif()
  endforeach()
  foreach(tgt torch torch_cpu torch_cuda c10 c10_cuda)
    if(TARGET ${tgt})
      get_target_property(_od_inc ${tgt} INTERFACE_INCLUDE_DIRECTORIES)
      if(_od_inc)
        list(TRANSFORM _od_inc REPLACE "^${_od_torch_prefix}/include$" "${_od_shadow}")
        set_target_properties(${tgt} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_od_inc}")
      endif()
    endif()
  endforeach()
  # The wheel's libtorch.so exports its own copy of std::filesystem (64
  # symbols, from the static libstdc++fs of its build compiler). Listed
  # before libstdc++.so.6 in a binary's NEEDED entries it wins the symbol
  # lookup, and its remove_all called a null pointer here: every target names
  # libstdc++ first. Likewise protobuf, of which it exports another version
  # than the libprotobuf that libonnx (the ONNX export) is built against.
  add_link_options("SHELL:-Wl,--push-state,--no-as-needed -lstdc++ -lprotobuf -Wl,--pop-state")
  message(STATUS "LibTorch ${Torch_VERSION} from ${_od_torch_prefix} (its bundled fmt/protobuf/oneDNN headers left out)")
endif()
message(STATUS "LibTorch: CUDA ${OMNIDIST_TORCH_CUDA}, NCCL ${OMNIDIST_TORCH_NCCL}")
