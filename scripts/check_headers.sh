#!/usr/bin/env bash
# Header hygiene, checked without compiling (the compile-alone check, CTest headers.compile_alone, covers only the
# headers this leaves to it):
#  - no public header includes PCL, CGAL, GDAL or Ceres (they belong in .cc files, linked PRIVATE);
#  - every public header has #pragma once;
#  - every foo.cc next to a foo.h includes foo.h first, so that compiling foo.cc proves foo.h self-contained.
#    Headers without such a .cc (header-only ones) are compiled alone by the header_check target.
cd "${1:-.}" || exit 2
dirs="core simulation sfm refraction bathymetry velocimetry discharge testing apps"
status=0
bad=$(grep -lE '#include[[:space:]]*<(pcl|CGAL|gdal|ceres)/' $(for d in $dirs; do [ "$d" = apps ] || echo "$d"/*.h; done) 2>/dev/null)
if [ -n "$bad" ]; then echo "public headers include heavy libraries: $bad"; status=1; fi
for d in $dirs; do
  for h in "$d"/*.h; do
    [ -f "$h" ] || continue
    grep -q '^#pragma once' "$h" || { echo "$h: no #pragma once"; status=1; }
    cc="${h%.h}.cc"
    [ -f "$cc" ] || continue
    first=$(grep -m1 -E '^[[:space:]]*#[[:space:]]*include' "$cc" | sed -E 's/^[^"<]*["<]([^">]+)[">].*/\1/')
    if [ "$first" != "$h" ]; then echo "$cc: includes '$first' first, not its own header $h"; status=1; fi
  done
done
[ $status -eq 0 ] && echo "headers clean"
exit $status
