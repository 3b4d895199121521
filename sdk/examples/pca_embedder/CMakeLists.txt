# A third-party manitrack plugin, built outside the manitrack tree against an installed SDK:
#
#   cmake --install <manitrack-build> --prefix $HOME/manitrack-sdk --component sdk
#   cmake -S . -B build -DCMAKE_PREFIX_PATH=$HOME/manitrack-sdk
#   cmake --build build
#   manitrack-plugins --plugin-path build --name example_pca
cmake_minimum_required(VERSION 3.20)
project(example_pca_embedder LANGUAGES CXX)

find_package(manitrack-sdk REQUIRED)
manitrack_add_plugin(example_pca SOURCES pca_embedder.cpp)
