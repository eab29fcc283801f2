"""Reads a .vtp particle snapshot with VTK's own XML reader and prints what it found as JSON.

Usage: python3 read_vtp.py FILE.vtp
Exits 3 with a message naming the packages when VTK is missing.
"""
import json
import sys

try:
    import vtk
    from vtk.util.numpy_support import vtk_to_numpy
except ImportError as error:
    sys.exit(f"{error}: pip install vtk pandas pyarrow")

reader = vtk.vtkXMLPolyDataReader()
reader.SetFileName(sys.argv[1])
reader.Update()
grid = reader.GetOutput()
data = grid.GetPointData()
arrays = {data.GetArrayName(k): vtk_to_numpy(data.GetArray(k)) for k in range(data.GetNumberOfArrays())}
print(json.dumps({
    "points": grid.GetNumberOfPoints(),
    "verts": grid.GetNumberOfVerts(),
    "arrays": {name: list(values.shape) for name, values in arrays.items()},
    "radius": [float(r) for r in arrays["radius"]],
    "velocity_x": [float(v[0]) for v in arrays["velocity"]],
    "type": [int(t) for t in arrays["type"]],
    "id": [int(i) for i in arrays["id"]],
    "z": [float(x[2]) for x in vtk_to_numpy(grid.GetPoints().GetData())],
    "mass": [float(m) for m in arrays["mass"]],
}))
