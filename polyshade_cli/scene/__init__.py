"""The scene: ``model`` (meshes with transforms and Phong materials, one camera, lights and
render settings), ``schema`` (every setting declared once) and ``reader`` (TOML scene
files)."""
