# Style of the headers derive writes (generated/pkmsens/gen/*.hpp, include/pkmsens/machine_code.hpp),
# applied by derive with the clang-format pinned in requirements-dev.txt so that the output is
# byte-identical on every machine.
BasedOnStyle: Google
ColumnLimit: 120
DerivePointerAlignment: false
PointerAlignment: Left
SortIncludes: Never
IncludeBlocks: Preserve
BreakStringLiterals: true
ReflowComments: true
