"""``sandsteer report``: the study's tables and figures from folders other commands wrote, as
one HTML page with the tables as CSV and Markdown and the figures as PNG and SVG."""
