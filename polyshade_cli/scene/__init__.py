"""The scene: ``model`` (meshes with transforms and Phong materials, one camera, lights and
render settings), ``schema`` (every setting declared once), ``values`` (the settings' values
as the command line spells them) and ``reader`` (TOML scene files)."""
