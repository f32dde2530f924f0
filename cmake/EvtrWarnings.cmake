# evtr_warnings(<target>): the project's warning set, as errors when EVTR_WERROR is on.
add_library(evtr_warnings INTERFACE)
target_compile_options(evtr_warnings INTERFACE
  -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wsign-conversion -Wnon-virtual-dtor
  -Wold-style-cast -Wcast-align -Woverloaded-virtual -Wimplicit-fallthrough
  # g++ 12 at -O3 reports -Wrestrict inside libstdc++'s std::string (GCC bug 105329): not ours.
  $<$<CXX_COMPILER_ID:GNU>:-Wno-restrict>
  $<$<BOOL:${EVTR_WERROR}>:-Werror>)

add_library(evtr_tuning INTERFACE)
if(EVTR_NATIVE)
  target_compile_options(evtr_tuning INTERFACE -march=native)
endif()
