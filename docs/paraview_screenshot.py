"""Render a run's ParaView series (``python -m liggghts_drum vtk``) to a PNG with ParaView itself.

Run it with ParaView's own Python, headless (Debian: ``apt-get install --no-install-recommends
paraview xvfb``; ``pvbatch`` needs an X display, which ``xvfb-run`` gives it)::

    .venv/bin/python -m liggghts_drum vtk RUN_DIR -o /tmp/pv --every 25
    xvfb-run -a pvbatch docs/paraview_screenshot.py /tmp/pv docs/figures/paraview_base_slice.png

It opens ``particles.pvd``, ``drum.pvd`` (and ``caps.pvd`` if present, hidden: it would cover the
bed) exactly as the ParaView GUI does (``PVDReader``), goes to the last time, draws each particle as a
sphere of its own radius coloured by its speed |v| with a colour legend, the drum shell as a
translucent surface with its edges, lifters solid, and looks down the drum axis from +z (the drum
turns counter-clockwise in the picture for rpm > 0) with a slight tilt so the shell shows as a band.
"""

import sys
from pathlib import Path

from paraview.simple import (  # ParaView's Python (pvbatch / pvpython), not the project's venv
    ColorBy,
    CreateView,
    GetColorTransferFunction,
    GetScalarBar,
    PVDReader,
    SaveScreenshot,
    Show,
    Text,
)


def main(series: str, png: str, width: int = 1100, height: int = 860) -> None:
    folder = Path(series)
    particles = PVDReader(FileName=str(folder / "particles.pvd"))
    drum = PVDReader(FileName=str(folder / "drum.pvd"))
    t = particles.TimestepValues[-1] if len(particles.TimestepValues) else 0.0

    view = CreateView("RenderView")
    view.ViewSize = [width, height]
    view.ViewTime = t
    view.OrientationAxesVisibility = 1
    view.Background = [1.0, 1.0, 1.0]
    try:  # ParaView >= 5.10 keeps the background in a palette unless told to use its own
        view.UseColorPaletteForBackground = 0
    except AttributeError:
        pass

    p = Show(particles, view)
    p.SetRepresentationType("Point Gaussian")
    p.ShaderPreset = "Sphere"
    p.ScaleByArray = 1
    p.SetScaleArray = ["POINTS", "radius"]
    p.ScaleTransferFunction.Points = [0.0, 0.0, 0.5, 0.0, 1.0, 1.0, 0.5, 0.0]  # identity: radius in m
    p.GaussianRadius = 1.0
    ColorBy(p, ("POINTS", "velocity", "Magnitude"))
    lut = GetColorTransferFunction("velocity")
    lut.ApplyPreset("Turbo", True)
    lut.RescaleTransferFunction(0.0, 0.35)
    bar = GetScalarBar(lut, view)
    bar.Title = "speed (m/s)"
    bar.ComponentTitle = ""
    bar.Visibility = 1
    bar.TitleColor = bar.LabelColor = [0.1, 0.1, 0.1]
    bar.TitleFontSize = bar.LabelFontSize = 20
    bar.WindowLocation = "Any Location"
    bar.Position = [0.85, 0.22]
    bar.ScalarBarLength = 0.5

    d = Show(drum, view)
    d.SetRepresentationType("Surface With Edges")
    d.ColorArrayName = ["POINTS", ""]
    d.DiffuseColor = d.AmbientColor = [0.75, 0.75, 0.78]
    d.EdgeColor = [0.35, 0.35, 0.4]
    d.Opacity = 0.35

    drum.UpdatePipeline(t)
    angle = drum.FieldData["drum_angle_rad"].GetRange()[0]  # written by liggghts_drum.paraview
    label = Text(Text=f"t = {t:.2f} s, drum turned {angle / 6.283185307179586:.2f} rev counter-clockwise; view from +z")
    lt = Show(label, view)
    lt.Color = [0.1, 0.1, 0.1]
    lt.FontSize = 22
    lt.WindowLocation = "Upper Center"

    bounds = drum.GetDataInformation().GetBounds()
    r = 0.5 * (bounds[1] - bounds[0])
    zc = 0.5 * (bounds[4] + bounds[5])
    view.CameraPosition = [0.18 * r, -0.6 * r, zc + 5.0 * r]
    view.CameraFocalPoint = [0.18 * r, 0.0, zc]
    view.CameraViewUp = [0.0, 1.0, 0.0]
    view.CameraViewAngle = 26.0
    SaveScreenshot(png, view, ImageResolution=[width, height])
    try:  # 256 colours (octree, dithered) keep the PNG < 300 kB; skipped without Pillow
        from PIL import Image

        img = Image.open(png).convert("RGB").quantize(256, method=Image.Quantize.FASTOCTREE)
        img.save(png, optimize=True)
    except ImportError:
        pass
    print(f"wrote {png}: t = {t:.3f} s, {particles.GetDataInformation().GetNumberOfPoints()} particles")


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit("usage: pvbatch docs/paraview_screenshot.py SERIES_DIR OUT.png")
    main(sys.argv[1], sys.argv[2])
