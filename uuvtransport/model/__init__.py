"""The MuJoCo model: every MJCF name, the scene builder, named physics access."""
