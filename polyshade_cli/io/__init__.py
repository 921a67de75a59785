"""Files in and out: ``mesh`` loads meshes (PLY, OBJ + MTL, STL, OFF) into ``MeshData``,
``image`` writes PNG and EXR images through OpenImageIO."""
