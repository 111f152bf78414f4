"""What an inspector sends on: review, PDF reports, exports, geographic copies, QGIS project."""
