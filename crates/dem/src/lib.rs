//! Periodic bonded-disk DEM cell.
