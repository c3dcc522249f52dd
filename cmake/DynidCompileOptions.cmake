# Compile options shared by the library, the program, the tests and the benchmarks.
function(dynid_set_compile_options target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor
                                           -Wcast-align -Woverloaded-virtual)
  if(DYNID_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
  # GCC 12 reports a false -Wrestrict inside std::string's operator+(const char*, string&&)
  # when it inlines it at -O2 and above (GCC bug 105329, fixed in 13).
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
    target_compile_options(${target} PRIVATE -Wno-restrict)
  endif()
  # Native code generation is the default: Eigen's small GEMMs run ~30% faster with AVX-512
  # than with AVX2 on our machines. DYNID_NATIVE=OFF gives a portable x86-64 build.
  if(DYNID_NATIVE)
    target_compile_options(${target} PUBLIC -march=native)
    # Keep Eigen's heap alignment at 16 bytes, as in the prebuilt Debian libraries that also
    # instantiate Eigen (Ceres): with AVX-512 Eigen would align to 64 bytes, and an Eigen
    # object allocated on one side and freed on the other corrupts the heap (seen in
    # ceres::Covariance's BDCSVD). AVX-512 code is still generated, with unaligned loads.
    target_compile_definitions(${target} PUBLIC EIGEN_MAX_ALIGN_BYTES=16)
    # GCC 12 reports false -Wmaybe-uninitialized inside its own AVX-512 intrinsics
    # (avx512fintrin.h, GCC bug 105593) whenever Eigen vectorises with AVX-512, and false
    # -Warray-bounds on the AVX-512 paths of small fixed-size Eigen vectors.
    if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
      target_compile_options(${target} PRIVATE -Wno-maybe-uninitialized -Wno-uninitialized -Wno-array-bounds)
    endif()
  endif()
  if(DYNID_SANITIZE)
    target_compile_options(${target} PUBLIC -fsanitize=${DYNID_SANITIZE} -fno-omit-frame-pointer
                                            -fno-sanitize-recover=all)
    target_link_options(${target} PUBLIC -fsanitize=${DYNID_SANITIZE})
  endif()
endfunction()
