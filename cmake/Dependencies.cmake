# Every dependency is a Debian 12 package installed by deploy/install-deps.sh.
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(OpenCV 4.6 REQUIRED COMPONENTS core imgproc imgcodecs videoio calib3d features2d flann video)
find_package(nlohmann_json 3.11 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(LibArchive REQUIRED)
find_package(ZLIB REQUIRED)
find_package(Threads REQUIRED)
# Platform (storage/, server/): SQLite metadata, SHA-256 from libcrypto, Beast/Asio (header-only).
find_package(SQLite3 3.35 REQUIRED)
find_package(OpenSSL 3 REQUIRED COMPONENTS Crypto)
find_package(Boost 1.74 REQUIRED)
find_package(Ceres 2.1 REQUIRED)  # non-linear least squares (probe calibration)
