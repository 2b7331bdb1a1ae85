// Placeholder translation unit: the CGAL Voronoi implementation arrives with the analysis module.
