This is a scene, honest.
Camera at 0 0 0, looking at -z.
