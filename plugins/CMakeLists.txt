# One plugin per folder (common/ holds code two plugins share, no plugin).
add_subdirectory(common)
add_subdirectory(gaussian_kde)
add_subdirectory(laplacian_eigenmaps)
add_subdirectory(motion_field)
add_subdirectory(nadaraya_watson)
add_subdirectory(pca)
add_subdirectory(random_walk)
add_subdirectory(rbf_regression)
