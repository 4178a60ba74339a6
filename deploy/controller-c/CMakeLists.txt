# The C reference of the NLPID cascade (docs/interface.md): plain C99 and <math.h>, built with
# warnings as errors so that it stays portable to a flight controller's compiler.
add_library(nlpid_cascade_c STATIC nlpid_cascade.c)
set_target_properties(nlpid_cascade_c PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
target_compile_options(nlpid_cascade_c PRIVATE -Werror -Wall -Wextra -pedantic -Wshadow
                       -Wstrict-prototypes -Wmissing-prototypes -Wdouble-promotion)
target_include_directories(nlpid_cascade_c PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(nlpid_cascade_c PUBLIC m)
