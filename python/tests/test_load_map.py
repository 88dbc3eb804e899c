"""trg.load_map goes through the same front door as the trg command (trg/load_map.hpp)."""
import os

import numpy as np
import pytest
from osgeo import gdal, osr

import trg

DATA = os.path.join(os.path.dirname(__file__), "..", "..", "data")
OLINDA = os.path.join(DATA, "olinda_50m.tif")


def write(path, arrays, driver="GTiff", gt=None, epsg=0, dtype=gdal.GDT_Float32):
    rows, cols = arrays[0].shape
    mem = gdal.GetDriverByName("MEM").Create("", cols, rows, len(arrays), dtype)
    if gt:
        mem.SetGeoTransform(gt)
    if epsg:
        srs = osr.SpatialReference()
        srs.ImportFromEPSG(epsg)
        mem.SetProjection(srs.ExportToWkt())
    for b, a in enumerate(arrays, 1):
        mem.GetRasterBand(b).WriteArray(a)
    gdal.GetDriverByName(driver).CreateCopy(str(path), mem)


def test_resolution_resamples_a_georeferenced_map_in_its_frame(tmp_path):
    z = np.fromfunction(lambda r, c: 0.01 * (r + c), (100, 100)).astype(np.float32)
    write(tmp_path / "utm.tif", [z], gt=(295000, 0.5, 0, 9116050, 0, -0.5), epsg=32725)
    m = trg.load_map(str(tmp_path / "utm.tif"), resolution=1.0)
    assert (m.rows, m.cols, m.resolution) == (50, 50, 1.0)
    assert (m.x_min, m.y_max) == (295000.0, 9116050.0)
    m = trg.load_map(OLINDA, resolution=0.1)
    assert m.extent == (0.0, 50.0, 0.0, 50.0) and m.cols == 500


def test_an_image_needs_a_z_range_and_a_band_is_chosen(tmp_path):
    png = tmp_path / "h.png"
    write(png, [np.full((20, 30), 1000, np.uint16)], driver="PNG", dtype=gdal.GDT_UInt16)
    with pytest.raises(trg.MapOptionError, match="z range"):
        trg.load_map(str(png), resolution=0.1)
    with pytest.raises(ValueError, match="resolution"):  # MapOptionError is a ValueError
        trg.load_map(str(png), z_range=(0, 65.535))
    m = trg.load_map(str(png), resolution=0.1, z_range=(0, 65.535))
    assert m.height_at(1.0, 1.0) == pytest.approx(1.0, abs=1e-5)
    bands = tmp_path / "bands.tif"
    write(bands, [np.full((20, 20), 10.0 * b, np.float32) for b in (1, 2, 3)], gt=(0, 0.1, 0, 2, 0, -0.1))
    assert trg.load_map(str(bands)).height_at(1, 1) == 10.0
    assert trg.load_map(str(bands), band=2).height_at(1, 1) == 20.0
    with pytest.raises(trg.MapOptionError, match="band 4 requested"):
        trg.load_map(str(bands), band=4)


def test_clouds_refuse_raster_options_and_empty_maps_are_refused(tmp_path):
    pcd = tmp_path / "c.pcd"
    pts = "\n".join(f"{0.05 + 0.1 * i} {0.05 + 0.1 * j} 0.5" for i in range(10) for j in range(10))
    pcd.write_text("VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 100\nHEIGHT 1\n"
                   "VIEWPOINT 0 0 0 1 0 0 0\nPOINTS 100\nDATA ascii\n" + pts + "\n")
    with pytest.raises(trg.MapOptionError, match="z range"):
        trg.load_map(str(pcd), resolution=0.1, z_range=(0, 1))
    with pytest.raises(trg.MapOptionError, match="resolution"):
        trg.load_map(str(pcd))
    assert trg.load_map(str(pcd), resolution=0.1, min_points=1).height_at(0.5, 0.5) == pytest.approx(0.5)
    void = tmp_path / "void.tif"
    write(void, [np.full((10, 10), np.nan, np.float32)], gt=(0, 0.1, 0, 1, 0, -0.1))
    with pytest.raises(trg.IoError, match="every height is unknown"):
        trg.load_map(str(void))
