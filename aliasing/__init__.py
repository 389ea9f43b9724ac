"""aliasing: render texture-mapped scenes with an own rasterizer and measure how texture filters
alias or blur, what they store and what they cost."""

__version__ = "0.1.0"
