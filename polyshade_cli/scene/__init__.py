"""The scene: ``model`` (meshes with transforms and Phong materials, one camera, lights and
render settings), ``schema`` (every setting declared once), ``values`` (the settings' values
as the command line spells them), and the TOML files: ``tomlfile`` (a file read and parsed
safely), ``fields`` (the value readers), ``sections`` (scene files' tables, ``load_scene``)
and ``manifest`` (batch manifests)."""
