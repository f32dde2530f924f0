# evtr_warnings(<target>): the project's warning set, as errors when EVTR_WERROR is on.
add_library(evtr_warnings INTERFACE)
target_compile_options(evtr_warnings INTERFACE
  -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wsign-conversion -Wnon-virtual-dtor
  -Wold-style-cast -Wcast-align -Woverloaded-virtual -Wimplicit-fallthrough
  $<$<BOOL:${EVTR_WERROR}>:-Werror>)

add_library(evtr_tuning INTERFACE)
if(EVTR_NATIVE)
  target_compile_options(evtr_tuning INTERFACE -march=native)
endif()
