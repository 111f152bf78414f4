"""Reading a survey: images, EXIF/XMP, POS tables, camera intrinsics, geodesy, poses, intake."""
