"""Launch files of the bam stack (``share/bam_bringup/launch``) and their arguments."""
