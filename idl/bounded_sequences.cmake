# fastddsgen 2.x (Debian 12) deserializes a sequence of enums by resizing the
# vector to the length read from the sample and only then reading the
# values: a 1 KB sample that claims 1.8e9 state kinds made the server
# allocate (and zero) 7 GB before the read failed (found by
# tests/fuzz/fuzz_wire_samples, kept in tests/fuzz/regressions/). fastcdr's
# own vector deserializers check the remaining payload first; this patch
# does the same for the generated ones: the payload must hold the values
# (4 bytes each) before anything is allocated, else NotEnoughMemoryException,
# which GuardedType turns into a refused sample.
file(READ ${FILE} text)
string(FIND "${text}" "ase_bounded_sequences" done)
if(done GREATER -1)
  return()
endif()
string(REGEX REPLACE
  "        (m_[a-z_]+)\\.resize\\(seq_length\\);\n"
  "        {  // ase_bounded_sequences (idl/bounded_sequences.cmake)\n            eprosima::fastcdr::Cdr::state before = dcdr.getState();\n            if (!dcdr.jump(static_cast<size_t>(seq_length) * 4))\n            {\n                throw eprosima::fastcdr::exception::NotEnoughMemoryException(\n                          eprosima::fastcdr::exception::NotEnoughMemoryException::NOT_ENOUGH_MEMORY_MESSAGE_DEFAULT);\n            }\n            dcdr.setState(before);\n        }\n        \\1.resize(seq_length);\n"
  text "${text}")
string(REGEX MATCHALL "resize\\(seq_length\\)" resizes "${text}")
string(REGEX MATCHALL "ase_bounded_sequences" patched "${text}")
list(LENGTH resizes total)
list(LENGTH patched count)
if(count EQUAL 0 OR NOT total EQUAL count)
  message(FATAL_ERROR "bounded_sequences.cmake: ${total} sequence resizes in ${FILE}, ${count} patched")
endif()
file(WRITE ${FILE} "${text}")
