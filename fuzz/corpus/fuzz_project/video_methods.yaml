project: {name: fuzz, crs: "EPSG:32633"}
inputs:
  photos: /
  gcps: /dev/null
  gcp_observations: /dev/null
  water_level_m: 1.0
  sections: /dev/null
  videos:
    - {name: a, file: /dev/null, camera: /dev/null, pose: /dev/null, method: lspiv}
    - {name: b, file: /dev/null, gcp_observations: /dev/null, method: stiv, intrinsics: estimate}
lspiv: {window_px: 24, mode: pairs, ortho: {cell_size_m: 0.02, bounds: [0, 0, 10, 10]}, background: on, mask: {erode_px: 2}}
stiv: {stiv: {stations: 8, method: tensor, section_line: [0, 0, 5, 5]}, frames: {max_frames: 100}, coregister: true}
