"""Opens the surface stage's rasters (dem.tif, hillshade.tif, depth.tif) and contours.geojson in QGIS, headless, and
checks each is valid with EPSG:32633 (the virtual river's CRS). Usage: python3 scripts/qgis_open_surface.py RUN/surface
(needs Debian's python3-qgis, not installed by install_deps.sh: issue 21's QGIS project test will be the CTest)."""
import os, sys
os.environ["QT_QPA_PLATFORM"] = "offscreen"
from qgis.core import QgsApplication, QgsRasterLayer, QgsVectorLayer
app = QgsApplication([], False); app.initQgis()
d = sys.argv[1]
ok = True
for name in ["hillshade.tif", "depth.tif", "dem.tif"]:
    l = QgsRasterLayer(os.path.join(d, name), name)
    e = l.extent()
    print(f"{name}: valid {l.isValid()}, CRS {l.crs().authid()}, {l.width()}x{l.height()}, bands {l.bandCount()}, extent {e.xMinimum():.2f} {e.yMinimum():.2f} {e.xMaximum():.2f} {e.yMaximum():.2f}")
    ok &= l.isValid() and l.crs().authid() == "EPSG:32633"
v = QgsVectorLayer(os.path.join(d, "contours.geojson"), "contours", "ogr")
f = next(v.getFeatures())
print(f"contours.geojson: valid {v.isValid()}, CRS {v.crs().authid()}, {v.featureCount()} features, fields {v.fields().names()}, first elevation {f['elevation_m']}")
ok &= v.isValid() and v.crs().authid() == "EPSG:32633" and v.featureCount() > 0
app.exitQgis()
print("QGIS check", "ok" if ok else "FAILED")
sys.exit(0 if ok else 1)
