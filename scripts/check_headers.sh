#!/usr/bin/env bash
# Fails when a public header includes PCL or CGAL (they belong in .cc files, linked PRIVATE).
cd "${1:-.}" || exit 2
bad=$(grep -lE '#include[[:space:]]*<(pcl|CGAL|gdal|ceres)/' core/*.h simulation/*.h sfm/*.h refraction/*.h \
      bathymetry/*.h velocimetry/*.h discharge/*.h testing/*.h 2>/dev/null)
if [ -n "$bad" ]; then echo "public headers include heavy libraries: $bad"; exit 1; fi
echo "headers clean"
