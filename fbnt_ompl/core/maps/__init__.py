"""Map loaders (ROS map_server, Moving AI, meshes, generated floor plans) and the shipped-map registry."""

from fbnt_ompl.core.maps.registry import list_maps, load_map

__all__ = ["list_maps", "load_map"]
