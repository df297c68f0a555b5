"""The add-on's preferences, and the button that installs sampeff into Blender's Python."""

import importlib.util
import os
import shlex
import subprocess
import sys
import tempfile
import time

import bpy
from bpy.props import EnumProperty, StringProperty

from . import library

__all__ = ["SAMPEFF_OT_install", "SampeffPreferences", "register", "unregister"]


def _forget(self, context):
    library.forget()


class SampeffPreferences(bpy.types.AddonPreferences):
    bl_idname = library.ADDON

    use: EnumProperty(
        name="Use",
        items=(
            ("AUTO", "Automatic", "The library in Blender's Python, else the command"),
            ("LIBRARY", "Library", "sampeff installed in Blender's Python"),
            ("COMMAND", "Command", "The sampeff command, on a temporary export of the mesh"),
        ),
        default="AUTO", update=_forget,
    )  # fmt: skip
    command: StringProperty(
        name="sampeff Command", default="sampeff", update=_forget,
        description="The sampeff executable (a name on the PATH, or a full path) for when "
        "sampeff is not installed in Blender's Python",
    )  # fmt: skip
    install_source: StringProperty(
        name="Package Source", default="",
        description="What the install button gives pip: empty for the sampeff wheel inside "
        "the add-on; or a sampeff source folder, a wheel, or a requirement such as "
        "sampeff==0.1.0",
    )  # fmt: skip
    pip_options: StringProperty(
        name="pip Options", default="",
        description="More pip options, e.g. --index-url URL, or --no-index --find-links FOLDER "
        "for a local index",
    )  # fmt: skip

    def draw(self, context):
        layout = self.layout
        found = library.backend(self)
        layout.label(text=found.detail, icon="CHECKMARK" if found.kind != "missing" else "ERROR")
        layout.prop(self, "use")
        layout.prop(self, "command")
        box = layout.box()
        box.prop(self, "install_source")
        if not self.install_source.strip():
            wheel = library.bundled_wheel()
            box.label(text=f"Installs {os.path.basename(wheel) if wheel else '(no wheel)'}")
        box.prop(self, "pip_options")
        box.operator(SAMPEFF_OT_install.bl_idname, icon="IMPORT")
        box.label(text=f"Into {library.site_packages()}")


def _pip_steps(context, folder):
    """The commands that install sampeff: ensurepip when pip is missing, then pip (its
    constraints file written in ``folder``)."""
    import numpy

    from .export import write_constraints

    prefs = library.preferences(context)
    source = (prefs.install_source.strip() if prefs else "") or library.bundled_wheel()
    if not source:
        raise ValueError(
            "no package source: this add-on has no sampeff wheel inside; set the package "
            "source in the add-on's preferences"
        )
    options = shlex.split(prefs.pip_options) if prefs else []
    target = library.site_packages()
    steps = []
    if importlib.util.find_spec("pip") is None:
        steps.append([sys.executable, "-m", "ensurepip", "--upgrade"])
    constraints = write_constraints(folder, {"numpy": numpy.__version__})
    steps.append(library.pip_command(source, target, constraints=constraints, options=options))
    return target, steps


class SAMPEFF_OT_install(bpy.types.Operator):
    bl_idname = "sampeff.install"
    bl_label = "Install sampeff into Blender's Python"
    bl_description = (
        "Run Blender's own pip to install sampeff and its dependencies (numpy, numba, scipy, "
        "...) into the add-on's folder; needs the package index (or a local one)"
    )

    def _start(self, context):
        self._folder = tempfile.TemporaryDirectory(prefix="sampeff-blender-pip-")
        try:
            target, self._steps = _pip_steps(context, self._folder.name)
        except BaseException:
            self._folder.cleanup()
            raise
        os.makedirs(target, exist_ok=True)
        self._target = target

    def _finish(self, code, output):
        self._folder.cleanup()
        library.forget()
        if code != 0:
            self.report({"ERROR"}, library.pip_failure(output))
            return {"CANCELLED"}
        library.add_site_packages()
        try:
            module = library.import_library()
        except Exception as err:  # noqa: BLE001 - a broken dependency: say what it is
            self.report({"ERROR"}, f"installed into {self._target}, but sampeff cannot be "
                                   f"imported: {type(err).__name__}: {err}")  # fmt: skip
            return {"CANCELLED"}
        self.report({"INFO"}, f"sampeff {getattr(module, '__version__', '?')} installed into "
                              f"{self._target}")  # fmt: skip
        return {"FINISHED"}

    def execute(self, context):
        try:
            self._start(context)
        except ValueError as err:
            self.report({"ERROR"}, str(err))
            return {"CANCELLED"}
        output = []
        for argv in self._steps:
            proc = subprocess.run(argv, capture_output=True, text=True, stdin=subprocess.DEVNULL,
                                  check=False)  # fmt: skip
            output.append(proc.stdout + proc.stderr)
            if proc.returncode != 0:
                return self._finish(proc.returncode, "\n".join(output))
        return self._finish(0, "\n".join(output))

    def invoke(self, context, event):
        try:
            self._start(context)
        except ValueError as err:
            self.report({"ERROR"}, str(err))
            return {"CANCELLED"}
        # pip's output, read when it ends: open across timer events, closed in modal()
        self._log = tempfile.TemporaryFile()  # noqa: SIM115
        self._proc = None
        self._started = time.monotonic()
        wm = context.window_manager
        self._timer = wm.event_timer_add(0.5, window=context.window)
        wm.modal_handler_add(self)
        return {"RUNNING_MODAL"}

    def _next(self):
        argv = self._steps.pop(0)
        self._proc = subprocess.Popen(argv, stdout=self._log, stderr=subprocess.STDOUT,
                                      stdin=subprocess.DEVNULL)  # fmt: skip

    def modal(self, context, event):
        if event.type != "TIMER":
            return {"PASS_THROUGH"}
        if self._proc is None:
            self._next()
        code = self._proc.poll()
        if code is None:
            seconds = int(time.monotonic() - self._started)
            context.workspace.status_text_set(f"Installing sampeff with pip... {seconds} s")
            return {"PASS_THROUGH"}
        if code == 0 and self._steps:
            self._next()
            return {"PASS_THROUGH"}
        context.window_manager.event_timer_remove(self._timer)
        context.workspace.status_text_set(None)
        self._log.seek(0)
        output = self._log.read().decode("utf-8", "replace")
        self._log.close()
        return self._finish(code, output)


_CLASSES = (SampeffPreferences, SAMPEFF_OT_install)


def register():
    for cls in _CLASSES:
        bpy.utils.register_class(cls)


def unregister():
    for cls in reversed(_CLASSES):
        bpy.utils.unregister_class(cls)
