// SPDX-License-Identifier: Apache-2.0
// The Crazyradio over libusb-1.0 (reference §1.4). Built without libusb, opening a radio link
// says so instead.
#include "cfguard/link/crazyradio.hpp"

#include <cctype>

#ifdef CFGUARD_HAVE_LIBUSB
#include <libusb.h>
#endif

namespace cfguard::gateway::link {

#ifdef CFGUARD_HAVE_LIBUSB
namespace {
constexpr std::uint16_t kVendor = 0x1915;
constexpr std::uint16_t kProduct = 0x7777;
constexpr unsigned char kOut = 0x01;
constexpr unsigned char kIn = 0x81;
// bmRequestType: host to device, vendor, device recipient (0x40).
constexpr std::uint8_t kVendorOut = static_cast<std::uint8_t>(LIBUSB_ENDPOINT_OUT) |
                                    static_cast<std::uint8_t>(LIBUSB_REQUEST_TYPE_VENDOR) |
                                    static_cast<std::uint8_t>(LIBUSB_RECIPIENT_DEVICE);

std::string usb_error(int code) { return libusb_error_name(code); }

class LibusbTransport final : public UsbTransport {
public:
    LibusbTransport(libusb_context* ctx, libusb_device_handle* h, std::uint16_t bcd)
        : ctx_(ctx), h_(h), bcd_(bcd) {}
    ~LibusbTransport() override {
        libusb_release_interface(h_, 0);
        libusb_close(h_);
        libusb_exit(ctx_);
    }
    LibusbTransport(const LibusbTransport&) = delete;
    LibusbTransport& operator=(const LibusbTransport&) = delete;

    std::optional<std::string> control_out(std::uint8_t request, std::uint16_t value,
                                           std::uint16_t index,
                                           std::span<const std::uint8_t> data) override {
        // libusb takes a non-const buffer for both directions; an OUT transfer only reads it.
        std::vector<unsigned char> buf(data.begin(), data.end());
        const int r = libusb_control_transfer(h_, kVendorOut, request, value, index, buf.data(),
                                              static_cast<std::uint16_t>(buf.size()), 1000);
        if (r < 0) {
            return "vendor request " + std::to_string(request) + ": " + usb_error(r);
        }
        return std::nullopt;
    }

    std::optional<std::string> bulk_out(std::span<const std::uint8_t> data,
                                        std::chrono::milliseconds timeout) override {
        std::vector<unsigned char> buf(data.begin(), data.end());
        int done = 0;
        const int r = libusb_bulk_transfer(h_, kOut, buf.data(), static_cast<int>(buf.size()),
                                           &done, static_cast<unsigned>(timeout.count()));
        if (r < 0) {
            return usb_error(r);
        }
        return std::nullopt;
    }

    std::variant<std::size_t, std::string> bulk_in(std::span<std::uint8_t> buffer,
                                                   std::chrono::milliseconds timeout) override {
        int done = 0;
        const int r = libusb_bulk_transfer(h_, kIn, buffer.data(), static_cast<int>(buffer.size()),
                                           &done, static_cast<unsigned>(timeout.count()));
        if (r < 0 && r != LIBUSB_ERROR_TIMEOUT) {
            return usb_error(r);
        }
        return static_cast<std::size_t>(std::max(done, 0));
    }

    [[nodiscard]] std::uint16_t bcd_device() const override { return bcd_; }

private:
    libusb_context* ctx_;
    libusb_device_handle* h_;
    std::uint16_t bcd_;
};

/// The device's serial number string, upper case; empty when it has none or cannot be read.
std::string serial_of(libusb_device* dev, const libusb_device_descriptor& d) {
    if (d.iSerialNumber == 0) {
        return {};
    }
    libusb_device_handle* h = nullptr;
    if (libusb_open(dev, &h) < 0) {
        return {};
    }
    unsigned char text[64] = {};
    const int n = libusb_get_string_descriptor_ascii(h, d.iSerialNumber, text, sizeof text);
    libusb_close(h);
    std::string s = n > 0 ? std::string(reinterpret_cast<char*>(text), static_cast<std::size_t>(n))
                          : std::string();
    for (auto& c : s) {
        c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
    }
    return s;
}
}  // namespace

std::variant<std::unique_ptr<UsbTransport>, std::string> open_usb_crazyradio(
    int index, const std::string& serial) {
    libusb_context* ctx = nullptr;
    if (const int r = libusb_init(&ctx); r < 0) {
        return "libusb could not start: " + usb_error(r);
    }
    libusb_device** list = nullptr;
    const ssize_t n = libusb_get_device_list(ctx, &list);
    if (n < 0) {
        libusb_exit(ctx);
        return "listing USB devices failed: " + usb_error(static_cast<int>(n));
    }
    libusb_device* found = nullptr;
    std::uint16_t bcd = 0;
    int seen = 0;
    for (ssize_t i = 0; i < n && found == nullptr; ++i) {
        libusb_device_descriptor d{};
        if (libusb_get_device_descriptor(list[i], &d) == 0 && d.idVendor == kVendor &&
            d.idProduct == kProduct) {
            const bool match = serial.empty() ? seen == index : serial_of(list[i], d) == serial;
            ++seen;
            if (match) {
                found = libusb_ref_device(list[i]);
                bcd = d.bcdDevice;
            }
        }
    }
    libusb_free_device_list(list, 1);
    const std::string which = serial.empty() ? std::to_string(index) : "with serial " + serial;
    if (found == nullptr) {
        libusb_exit(ctx);
        if (seen == 0) {
            return std::string("no Crazyradio found (USB 1915:7777): is the dongle plugged in?");
        }
        return "Crazyradio " + which + " not found: " + std::to_string(seen) +
               " dongle(s) present, numbered from 0";
    }
    libusb_device_handle* h = nullptr;
    const int r = libusb_open(found, &h);
    libusb_unref_device(found);
    if (r < 0) {
        libusb_exit(ctx);
        if (r == LIBUSB_ERROR_ACCESS) {
            return "no permission to open Crazyradio " + which +
                   " (install Bitcraze's udev rule for 1915:7777, or run as root)";
        }
        return "opening Crazyradio " + which + " failed: " + usb_error(r);
    }
#ifdef __linux__
    // As cflib does on Linux: a USB reset first, so that a dongle left mid-transfer by a
    // crashed program starts clean. If it re-enumerates, this handle is gone: the caller's
    // next attempt (the gateway retries once a second) finds it again.
    if (const int z = libusb_reset_device(h); z < 0) {
        libusb_close(h);
        libusb_exit(ctx);
        return z == LIBUSB_ERROR_NOT_FOUND
                   ? "Crazyradio " + which + " re-enumerated after its USB reset: try again"
                   : "resetting Crazyradio " + which + " failed: " + usb_error(z);
    }
#endif
    // As cflib: configuration 1 (a dongle another program left unconfigured answers nothing).
    if (const int c = libusb_set_configuration(h, 1); c < 0 && c != LIBUSB_ERROR_BUSY) {
        libusb_close(h);
        libusb_exit(ctx);
        return "configuring Crazyradio " + which + " failed: " + usb_error(c);
    }
    if (const int c = libusb_claim_interface(h, 0); c < 0) {
        libusb_close(h);
        libusb_exit(ctx);
        if (c == LIBUSB_ERROR_BUSY) {
            return "Crazyradio " + which +
                   " is in use by another program (a cfclient or another gateway?)";
        }
        return "claiming Crazyradio " + which + " failed: " + usb_error(c);
    }
    return std::unique_ptr<UsbTransport>(std::make_unique<LibusbTransport>(ctx, h, bcd));
}
#else
std::variant<std::unique_ptr<UsbTransport>, std::string> open_usb_crazyradio(
    int /*index*/, const std::string& /*serial*/) {
    return std::string(
        "this build has no libusb-1.0: radio links are unavailable "
        "(install libusb-1.0-0-dev, deploy/bootstrap.sh does, and rebuild)");
}
#endif

}  // namespace cfguard::gateway::link
