# Every file in tests/examples/*.cpp and *.py, and every file of EXTRA (;-separated), must appear
# verbatim in README.md (inside a code block), so that the examples the README shows are the ones
# the test suite compiles and runs.
file(READ "${README}" readme)
file(GLOB examples "${EXAMPLES}/*.cpp" "${EXAMPLES}/*.py")
string(REPLACE "," ";" extra "${EXTRA}")
foreach(example IN LISTS examples extra)
  file(READ "${example}" code)
  string(FIND "${readme}" "${code}" at)
  if(at EQUAL -1)
    message(FATAL_ERROR "README.md does not show ${example} verbatim")
  endif()
endforeach()
message(STATUS "README shows every example")
