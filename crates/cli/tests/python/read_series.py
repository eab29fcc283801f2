"""Reads a run's particle snapshot series with OVITO's Python module and VTK's XML readers
(the `.pvd` series), and the LAMMPS-style dump series with OVITO, and prints what each found
as JSON.

Usage: python3 read_series.py RUN_DIR/snapshots/particles.pvd
Exits with a message naming the packages when either is missing.
"""
import json
import os
import sys
import xml.etree.ElementTree as ElementTree

try:
    import vtk
    from vtk.util.numpy_support import vtk_to_numpy
    from ovito.io import import_file
except ImportError as error:
    sys.exit(f"{error}: pip install vtk ovito")

pvd = sys.argv[1]
folder = os.path.dirname(pvd)

pipeline = import_file(pvd)
ovito_frames = []
for frame in range(pipeline.num_frames):
    data = pipeline.compute(frame)
    particles = data.particles
    cell = data.cell
    ovito_frames.append({
        "time": float(data.attributes.get("Time", data.attributes.get("Timestep", float("nan")))),
        "count": int(particles.count),
        "radius": [float(r) for r in particles["Radius"][...]],
        "ids": [int(i) for i in particles["Particle Identifier"][...]],
        "properties": sorted(particles.keys()),
        "cell": None if cell is None else [[float(x) for x in row] for row in cell[...]],
    })

dump = import_file(os.path.join(folder, "particles_*.dump"))
dump_frames = []
for frame in range(dump.num_frames):
    data = dump.compute(frame)
    particles = data.particles
    types = particles.particle_types
    names = {t.id: t.name for t in types.types}
    kinds = [names[int(t)] for t in types[...]]
    dump_frames.append({
        "time": float(data.attributes["Time"]),
        "timestep": int(data.attributes["Timestep"]),
        "count": int(particles.count),
        "type_counts": {name: kinds.count(name) for name in sorted(set(kinds))},
        "properties": sorted(particles.keys()),
        "pbc": [bool(p) for p in data.cell.pbc],
        "cell": [[float(x) for x in row] for row in data.cell[...]],
        "ids": [int(i) for i in particles["Particle Identifier"][...]],
        "speed": [float(v) for v in particles["Velocity Magnitude"][...]],
    })

vtk_frames = []
for dataset in ElementTree.parse(pvd).getroot().iter("DataSet"):
    reader = vtk.vtkXMLMultiBlockDataReader()
    reader.SetFileName(os.path.join(folder, dataset.get("file")))
    reader.Update()
    blocks = reader.GetOutput()
    particles, box = blocks.GetBlock(0), blocks.GetBlock(1)
    point_data = particles.GetPointData()
    arrays = {point_data.GetArrayName(k): vtk_to_numpy(point_data.GetArray(k))
              for k in range(point_data.GetNumberOfArrays())}
    vtk_frames.append({
        "time": float(dataset.get("timestep")),
        "count": int(particles.GetNumberOfPoints()),
        "verts": int(particles.GetNumberOfVerts()),
        "arrays": {name: list(values.shape) for name, values in arrays.items()},
        "radius": [float(r) for r in arrays["radius"]],
        "box_bounds": list(box.GetBounds()),
        "periodic": [int(p) for p in vtk_to_numpy(box.GetCellData().GetArray("periodic")).ravel()],
    })

print(json.dumps({"ovito": ovito_frames, "vtk": vtk_frames, "dump": dump_frames}))
