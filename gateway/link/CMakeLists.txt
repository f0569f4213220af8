# SPDX-License-Identifier: Apache-2.0
# Links that carry CRTP: UDP (datagrams), the Crazyradio over libusb-1.0, an in-memory pair for
# tests.
find_package(Threads REQUIRED)
find_package(PkgConfig)
if(PkgConfig_FOUND)
  pkg_check_modules(LIBUSB IMPORTED_TARGET libusb-1.0)
endif()
cfguard_add_library(link
  SOURCES src/uri.cpp src/memory_link.cpp src/udp_link.cpp src/crazyradio.cpp
          src/libusb_transport.cpp
  PUBLIC_DEPS cfguard::crtp Threads::Threads)
target_include_directories(link PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
if(LIBUSB_FOUND)
  target_link_libraries(link PRIVATE PkgConfig::LIBUSB)
  target_compile_definitions(link PRIVATE CFGUARD_HAVE_LIBUSB=1)
else()
  message(WARNING "libusb-1.0 not found: radio:// links will report that they are unavailable")
endif()
