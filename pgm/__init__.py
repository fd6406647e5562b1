"""pgm package."""
