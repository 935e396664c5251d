#include "render/image.h"

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#define STB_IMAGE_WRITE_IMPLEMENTATION
#include <stb/stb_image_write.h>
#define STB_IMAGE_IMPLEMENTATION
#define STBI_ONLY_PNG
#include <stb/stb_image.h>

namespace wallsync::render {

Image::Image(int w, int h, Rgba8 fill) : width(w), height(h), rgba(4 * std::size_t(w) * h) {
  for (std::size_t i = 0; i < rgba.size(); i += 4) {
    rgba[i] = fill.r;
    rgba[i + 1] = fill.g;
    rgba[i + 2] = fill.b;
    rgba[i + 3] = fill.a;
  }
}

Rgba8 Image::at(int x, int y) const {
  const std::size_t i = 4 * (std::size_t(y) * width + x);
  return {rgba[i], rgba[i + 1], rgba[i + 2], rgba[i + 3]};
}

void Image::set(int x, int y, Rgba8 c) {
  const std::size_t i = 4 * (std::size_t(y) * width + x);
  rgba[i] = c.r;
  rgba[i + 1] = c.g;
  rgba[i + 2] = c.b;
  rgba[i + 3] = c.a;
}

void make_opaque(Image& image) {
  for (std::size_t i = 3; i < image.rgba.size(); i += 4) image.rgba[i] = 255;
}

int channel_difference(Rgba8 a, Rgba8 b) {
  return std::max({std::abs(a.r - b.r), std::abs(a.g - b.g), std::abs(a.b - b.b)});
}

namespace {

void append_bytes(void* context, void* data, int size) {
  auto* out = static_cast<std::vector<unsigned char>*>(context);
  const auto* bytes = static_cast<const unsigned char*>(data);
  out->insert(out->end(), bytes, bytes + size);
}

Error write_error(const std::string& path, int err) {
  return make_error(ErrorCode::kIo, std::string("cannot write PNG file: ") + std::strerror(err),
                    {path, 0, 0});
}

// Writes every byte to `fd` and closes it; returns 0 or the first errno.
int write_and_close(int fd, const std::vector<unsigned char>& bytes) {
  int err = 0;
  for (std::size_t done = 0; done < bytes.size() && err == 0;) {
    const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (n > 0) {
      done += static_cast<std::size_t>(n);
    } else if (n == 0) {
      err = EIO;
    } else if (errno != EINTR) {
      err = errno;
    }
  }
  // close can be the first to report a failed write (e.g. on NFS).
  if (::close(fd) != 0 && err == 0 && errno != EINTR) err = errno;
  return err;
}

// A distinct temporary name next to `path`, unique across threads and processes.
std::string temp_name(const std::string& path) {
  static std::atomic<unsigned> counter{0};
  return path + ".tmp." + std::to_string(::getpid()) + "." + std::to_string(counter++);
}

}  // namespace

Status write_png(const Image& image, const std::string& path) {
  if (image.empty()) return make_error(ErrorCode::kInvalidInput, "empty image", {path, 0, 0});
  // stbi_write_png ignores fwrite and fclose errors, so encode in memory and write ourselves.
  std::vector<unsigned char> png;
  if (stbi_write_png_to_func(append_bytes, &png, image.width, image.height, 4, image.rgba.data(),
                             image.width * 4) == 0) {
    return make_error(ErrorCode::kIo, "cannot encode PNG file", {path, 0, 0});
  }
  auto in_place = [&]() -> Status {
    const int fd = ::open(path.c_str(), O_WRONLY | O_TRUNC | O_CLOEXEC);
    if (fd < 0) return write_error(path, errno);
    if (const int err = write_and_close(fd, png); err != 0) return write_error(path, err);
    return {};
  };
  // Devices, FIFOs and symlinks are written in place: renaming over them would replace them.
  struct stat st {};
  const bool exists = ::lstat(path.c_str(), &st) == 0;
  if (exists && !S_ISREG(st.st_mode)) return in_place();
  // A regular file is replaced only once it is complete: a failure never leaves a truncated PNG.
  const std::string temp = temp_name(path);
  const int fd = ::open(temp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
  // A writable file in a folder we may not create in is still the user's to overwrite.
  if (fd < 0) {
    const int open_err = errno;
    if (open_err == EACCES && exists && ::access(path.c_str(), W_OK) == 0) return in_place();
    return write_error(path, open_err);
  }
  // The replacement keeps the permissions the file had.
  if (exists) (void)::fchmod(fd, st.st_mode & 07777);
  int err = write_and_close(fd, png);
  if (err == 0 && ::rename(temp.c_str(), path.c_str()) != 0) err = errno;
  if (err != 0) {
    ::unlink(temp.c_str());
    return write_error(path, err);
  }
  return {};
}

Result<Image> read_png(const std::string& path) {
  // Opened here, not by stbi_load, whose "can't fopen" hides the OS's reason.
  std::FILE* file = std::fopen(path.c_str(), "rb");
  if (file == nullptr) {
    return make_error(ErrorCode::kInvalidInput, std::string("cannot open PNG file: ") + std::strerror(errno),
                      {path, 0, 0});
  }
  int w = 0, h = 0, channels = 0;
  errno = 0;
  stbi_uc* data = stbi_load_from_file(file, &w, &h, &channels, 4);
  // A read error (a directory, EIO) is the OS's to explain, not the decoder's.
  const int read_errno = std::ferror(file) != 0 ? (errno != 0 ? errno : EIO) : 0;
  std::fclose(file);  // read-only: close can't lose data
  if (data == nullptr) {
    if (read_errno != 0) {
      return make_error(ErrorCode::kInvalidInput,
                        std::string("cannot read PNG file: ") + std::strerror(read_errno), {path, 0, 0});
    }
    const char* why = stbi_failure_reason();
    return make_error(ErrorCode::kInvalidInput,
                      std::string("not a valid PNG file (") + (why ? why : "unknown reason") + ")",
                      {path, 0, 0});
  }
  Image out;
  out.width = w;
  out.height = h;
  out.rgba.assign(data, data + 4 * std::size_t(w) * h);
  stbi_image_free(data);
  return out;
}

}  // namespace wallsync::render
