# The batch engines (scripts/station.smk, scripts/snakemake/*) against tests/batch/fake_rivermetry.py;
# docs/batch_engines.md. Needs no build target. From tests/CMakeLists.txt: add_subdirectory(batch)
# (or include(${CMAKE_SOURCE_DIR}/tests/batch/CMakeLists.txt)).
# batch.snakemake_local: Snakemake on this machine (~25-40 s; fails without snakemake, an install_deps.sh package).
# batch.snakemake_slurm: opt-in, RIVERMETRY_SLURM_TESTS=1 in ctest's environment; starts a single-node Slurm
# (scripts/slurm_local.sh, as root) unless one runs, runs both profiles (~5 min here under load), stops it again.
add_test(NAME batch.snakemake_local
         COMMAND ${CMAKE_CURRENT_LIST_DIR}/test_engines.sh local ${CMAKE_BINARY_DIR}/test_tmp/batch_local)
set_tests_properties(batch.snakemake_local PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300 LABELS batch)
add_test(NAME batch.snakemake_slurm
         COMMAND ${CMAKE_CURRENT_LIST_DIR}/test_engines.sh slurm ${CMAKE_BINARY_DIR}/test_tmp/batch_slurm)
set_tests_properties(batch.snakemake_slurm PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 900 LABELS "batch;slurm"
                     RUN_SERIAL TRUE)
# station.batch: the real rivermetry on the virtual river's station preset (tests/batch/test_station.py): accuracy per
# video and of the rating curve against the truth, adding videos, a killed batch, the Snakemake engine.
if(Python_EXECUTABLE)
  add_test(NAME station.batch
           COMMAND ${Python_EXECUTABLE} -m pytest -q -s -p no:cacheprovider ${CMAKE_CURRENT_LIST_DIR}/test_station.py)
  set_tests_properties(station.batch PROPERTIES LABELS batch TIMEOUT 1800 COST 85 ENVIRONMENT
    "RIVERMETRY_BIN=$<TARGET_FILE:rivermetry>;RIVERMETRY_STATION_DIR=${CMAKE_BINARY_DIR}/test_tmp/station")
endif()
