# Writes an UNBOUNDED copy of idl/ase.idl (every string<N> a string, every
# bounded sequence unbounded): the same types and the same CDR bytes, so a
# program built from it talks to asered as a foreign implementation could,
# and can send what the bounded generated types cannot hold.
#   cmake -DIN=idl/ase.idl -DOUT=.../ase.idl -P unbounded_idl.cmake
file(READ "${IN}" idl)
# Keys get a bound far above the server's (a stock unbounded key stops at 255
# characters in the writer's own key buffer): the writer can then send ids of
# up to 100000 characters, as a foreign implementation could.
string(REGEX REPLACE "@key string<[A-Z_0-9]+>" "@key string<100016>" idl "${idl}")
string(REGEX REPLACE "sequence<string<[A-Z_0-9]+>, *[A-Z_0-9]+>" "sequence<string>" idl "${idl}")
string(REGEX REPLACE "([^y]) string<[A-Z_0-9]+>" "\\1 string" idl "${idl}")
file(WRITE "${OUT}" "${idl}")
