"""The report's 3D views, rendered in a child process (``python -m aliasing.report.views_job``) so
that a machine whose VTK cannot render off screen costs the report its views, not the report;
what stopped them is reported with its cause and the matching fix."""

from __future__ import annotations

import os
from pathlib import Path

__all__ = ["render_report_views", "start_report_views", "VIEW_TIMEOUT_S"]

VIEW_TIMEOUT_S = 180


def render_report_views(scene_data: dict, out_dir, *, stem: str = "footprints", window_size=(1800, 1000)) -> dict:
    """The footprint views of a scene (given as a parsed-TOML mapping) for a report, rendered in a
    child process so that a machine whose VTK cannot render off screen (no EGL/GL libraries)
    costs the report its views, not the report: ``{"png", "html", "pixel"}`` paths and the
    selected pixel, or ``{"error": why}`` (the actual cause and the fix that matches it)."""
    return start_report_views(scene_data, out_dir, stem=stem, window_size=window_size).result()


class _ViewsJob:
    """A running `render_report_views` child: `result` waits for its answer."""

    def __init__(self, proc, job):
        self.proc, self.job = proc, job

    def result(self) -> dict:
        import json
        import subprocess

        try:
            stdout, stderr = self.proc.communicate(timeout=VIEW_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.communicate()
            return {"error": f"the 3D views took over {VIEW_TIMEOUT_S} s to render; run `aliasing view` on the scenario to see why"}
        lines = [ln for ln in stdout.splitlines() if ln.startswith("{")]
        answer = json.loads(lines[-1]) if lines else {}
        if self.proc.returncode == 0 and "png" in answer:
            return answer
        return {"error": _why_no_views(answer, self.proc.returncode, stderr or "")}


def start_report_views(scene_data: dict, out_dir, *, stem: str = "footprints", window_size=(1800, 1000)) -> _ViewsJob:
    """Start `render_report_views` in its child process and return at once (the report draws its
    figures meanwhile)."""
    import json
    import subprocess
    import sys

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    job = {"scene": scene_data, "png": str(out_dir / f"{stem}.png"), "html": str(out_dir / f"{stem}.html"), "window": list(window_size)}
    proc = subprocess.Popen([sys.executable, "-m", "aliasing.report.views_job"], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env={**os.environ, "PYVISTA_OFF_SCREEN": "true"})
    try:  # the job is small (a scene mapping): it fits the pipe, and the child reads it first
        proc.stdin.write(json.dumps(job))
        proc.stdin.close()
    except BrokenPipeError:  # the child died at start: result() reads why
        pass
    proc.stdin = None  # closed: communicate() must not flush it
    return _ViewsJob(proc, job)


_MESA_FIX = "install Mesa's EGL and GL drivers (apt-get install libegl1 libegl-mesa0 libgl1-mesa-dri) and write the report again"
_GL_WORDS = ("egl", "glx", "opengl", "libgl", "display", "mesa", "vtkxopengl", "vtkegl", "render window")


def _why_no_views(answer: dict, returncode: int, stderr: str) -> str:
    """The report's sentence for views that could not be made: the actual cause (the child's
    exception type and message, or how it died) and the fix that matches it."""
    if "error_type" in answer:
        kind, msg, stage = answer["error_type"], answer["error_message"], answer.get("stage", "rendering")
        if kind == "MissingComponentError":
            return f"{msg}"
        if kind in ("ImportError", "ModuleNotFoundError"):
            return f"{stage} failed ({kind}: {msg}); run `pip install -e .` to install the project's dependencies, then write the report again"
        fix = _MESA_FIX if any(w in msg.lower() for w in _GL_WORDS) else (
            "run `aliasing view` on the scenario with --screenshot to see the whole error")
        return f"{stage} failed ({kind}: {msg}); {fix}"
    how = f"signal {-returncode}" if returncode < 0 else f"exit {returncode}"
    tail = " ".join(stderr.strip().splitlines()[-3:])[-400:]
    fix = _MESA_FIX if (returncode < 0 or any(w in stderr.lower() for w in _GL_WORDS)) else (
        "run `aliasing view` on the scenario with --screenshot to see the whole error")
    return f"VTK stopped while rendering the 3D views off screen ({how}{': ' + tail if tail else ''}); {fix}"


def _report_job():
    """Child process of `render_report_views`: a JSON job on stdin, a JSON answer on stdout: the
    paths and the selected pixel, or the exception's type and message and the stage it stopped at."""
    import json
    import sys

    from aliasing.report.views import FootprintViews, _pv
    from aliasing.scene import parse_scene

    job = json.loads(sys.stdin.read())
    stage = "loading pyvista"
    try:
        pv = _pv()
        pv.OFF_SCREEN = True
        stage = "rendering the views off screen"
        views = FootprintViews(parse_scene(job["scene"], source="<report scenario>"), off_screen=True, window_size=tuple(job["window"]))
        views.screenshot(job["png"])
        stage = "exporting the interactive vtk.js page"
        views.export_html(job["html"])
    except Exception as e:  # the report says what happened; a crash (signal) is read from the exit status
        print(json.dumps({"error_type": type(e).__name__, "error_message": " ".join(str(e).split())[:600], "stage": stage}))
        sys.exit(1)
    print(json.dumps({"png": job["png"], "html": job["html"], "pixel": list(views.selected), "lod": views.footprint.lod,
                      "anisotropy": views.footprint.anisotropy}))
    views.close()


if __name__ == "__main__":
    _report_job()
