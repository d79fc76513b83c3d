"""Every menu item and shortcut of the app, declared in one table.

Each row names the menu, the text, the shortcut and the MainWindow method it calls; ``checkable`` rows toggle.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class ActionSpec:
    name: str
    menu: str
    text: str
    handler: str
    shortcut: str = ""
    checkable: bool = False
    tip: str = ""


ACTIONS: tuple[ActionSpec, ...] = (
    ActionSpec("open_mesh", "&File", "&Open mesh...", "open_mesh_dialog", "Ctrl+O", tip="OBJ, PLY, glTF or GLB"),
    ActionSpec("open_example", "&File", "Open &example character", "open_first_launch", "Ctrl+D"),
    ActionSpec("open_demo", "&File", "Open &procedural creature", "open_demo"),
    ActionSpec("open_model", "&File", "Open &model folder...", "open_model_dialog", "Ctrl+M"),
    ActionSpec("open_style_set", "&File", "Open &style set folder...", "open_style_set_dialog"),
    ActionSpec("save_labels", "&File", "&Save labels", "save_labels", "Ctrl+S",
               tip="the seam labels sidecar beside the mesh file (<mesh>.seams.json), read back when it is opened"),
    ActionSpec("save_labels_as", "&File", "Save mesh and labels &as...", "save_labels_as_dialog", "Ctrl+Shift+S",
               tip="the mesh as OBJ with its labels sidecar beside it"),
    ActionSpec("recover", "&File", "Re&cover edits...", "recover_dialog",
               tip="unsaved edits kept from earlier sessions, discarded or replaced meshes"),
    ActionSpec("export_uv", "&File", "&Export UV map...", "export_uv_dialog", "Ctrl+E", tip="OBJ or glTF"),
    ActionSpec("export_report", "&File", "Export &report...", "export_report_dialog", "Ctrl+Shift+E"),
    ActionSpec("screenshot", "&File", "Save screens&hot...", "screenshot_dialog"),
    ActionSpec("quit", "&File", "&Quit", "close", "Ctrl+Q"),
    ActionSpec("undo", "&Edit", "&Undo", "undo", "Ctrl+Z"),
    ActionSpec("redo", "&Edit", "&Redo", "redo", "Ctrl+Shift+Z"),
    ActionSpec("accept", "&Edit", "&Accept prediction as labels", "accept_prediction", "Ctrl+Return"),
    ActionSpec("clear_path", "&Edit", "Clear path start", "clear_path", "Esc"),
    ActionSpec("tool_view", "&Tools", "&View / select shell", "tool_view", "V"),
    ActionSpec("tool_add", "&Tools", "&Add seam edge", "tool_add", "A"),
    ActionSpec("tool_erase", "&Tools", "&Erase seam edge", "tool_erase", "E"),
    ActionSpec("tool_path", "&Tools", "Seam &path between vertices", "tool_path", "P"),
    ActionSpec("tool_brush", "&Tools", "&Brush seams", "tool_brush", "B"),
    ActionSpec("tool_brush_erase", "&Tools", "Brush e&rase", "tool_brush_erase", "Shift+B"),
    ActionSpec("reset_view", "&View", "&Reset view", "reset_view", "R"),
    ActionSpec("show_shells", "&View", "Colour &shells", "toggle_shells", "S", checkable=True),
    ActionSpec("show_labels", "&View", "Show &labels instead of prediction", "toggle_labels", "L",
               checkable=True),
    ActionSpec("show_wireframe", "&View", "Show &wireframe", "toggle_wireframe", "W", checkable=True,
               tip="every mesh edge, coloured by seam probability (off: only the likely seams)"),
    ActionSpec("add_to_style", "St&yle set", "&Add current mesh", "add_to_style_set", "Ctrl+Shift+A"),
    ActionSpec("retrain", "St&yle set", "&Retrain on style set", "retrain", "Ctrl+T"),
    ActionSpec("cancel_training", "St&yle set", "&Cancel training", "cancel_training"),
)
