# fastddsgen 2.x (Debian 12) calls registeraseTypes() from the constructor of
# every generated struct, and that function adds every TypeObject to Fast
# DDS's factory again each time: constructing one JobResult (its nested
# matrices included) cost about 1.8 ms, most of a journal's read-back (perf:
# TypeObjectFactory::add_type_object, TypeIdentifier::operator==). Run the
# registration once per process instead, as later fastddsgen versions do.
file(READ ${FILE} text)
string(FIND "${text}" "ase_register_types_once" done)
if(done GREATER -1)
  return()
endif()
string(REPLACE "void registeraseTypes()\n{" "static void ase_register_all_types()\n{" text "${text}")
string(FIND "${text}" "static void ase_register_all_types()" found)
if(found EQUAL -1)
  message(FATAL_ERROR "register_once.cmake: registeraseTypes() not found in ${FILE}")
endif()
string(APPEND text "
#include <mutex>

// ase_register_types_once (idl/register_once.cmake)
void registeraseTypes()
{
    static std::once_flag once;
    std::call_once(once, ase_register_all_types);
}
")
file(WRITE ${FILE} "${text}")
