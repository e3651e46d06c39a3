#include "engine/surface/surface.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <string>
#include <system_error>

#include <vtkCellArray.h>
#include <vtkFloatArray.h>
#include <vtkFlyingEdges3D.h>
#include <vtkImageData.h>
#include <vtkMassProperties.h>
#include <vtkMatrix3x3.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkSTLReader.h>
#include <vtkSTLWriter.h>
#include <vtkSmartPointer.h>
#include <vtkUnsignedCharArray.h>
#include <vtkXMLImageDataReader.h>
#include <vtkXMLImageDataWriter.h>
#include <vtkXMLPolyDataReader.h>
#include <vtkXMLPolyDataWriter.h>

#include <Eigen/LU>

#include "engine/core/error.h"

namespace skinmap {

struct Surface::Impl {
  vtkSmartPointer<vtkPolyData> mesh = vtkSmartPointer<vtkPolyData>::New();
};

namespace {

namespace fs = std::filesystem;

// VTK writers report failure through error codes, not exceptions; writing to a sibling
// and renaming makes the result atomic.
template <class Writer>
void write_atomically(Writer& writer, const fs::path& path, const char* what) {
  const fs::path tmp = path.string() + ".partial";
  writer.SetFileName(tmp.c_str());
  const int ok = writer.Write();
  if (ok != 1 || writer.GetErrorCode() != 0) {
    std::error_code ignored;
    fs::remove(tmp, ignored);
    throw Error(ErrorKind::kIo, std::string("write ") + what, path.string(), "VTK could not write the file");
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) throw Error(ErrorKind::kIo, std::string("write ") + what, path.string(), ec.message());
}

std::string extension(const fs::path& path) {
  std::string e = path.extension().string();
  for (char& c : e) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return e;
}

}  // namespace

Surface::Surface() : impl_(std::make_unique<Impl>()) {}
Surface::Surface(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Surface::~Surface() = default;
Surface::Surface(Surface&&) noexcept = default;
Surface& Surface::operator=(Surface&&) noexcept = default;

std::int64_t Surface::triangle_count() const { return impl_->mesh->GetNumberOfPolys(); }

SurfaceMeasures Surface::measure() const {
  SurfaceMeasures m;
  m.triangles = triangle_count();
  if (m.triangles == 0) return m;
  vtkNew<vtkMassProperties> mass;
  mass->SetInputData(impl_->mesh);
  mass->Update();
  m.volume_ml = mass->GetVolume() * 1e-3;
  m.area_mm2 = mass->GetSurfaceArea();
  return m;
}

void Surface::write_stl(const fs::path& path) const {
  vtkNew<vtkSTLWriter> writer;
  writer->SetInputData(impl_->mesh);
  writer->SetFileTypeToBinary();
  write_atomically(*writer, path, "STL surface");
}

void Surface::write_vtp(const fs::path& path) const {
  vtkNew<vtkXMLPolyDataWriter> writer;
  writer->SetInputData(impl_->mesh);
  writer->SetDataModeToBinary();
  write_atomically(*writer, path, "VTP surface");
}

Surface extract_surface(const Segmentation& s) {
  if (s.inside_voxels == 0)
    throw Error(ErrorKind::kInvalidData, "extract a surface", "segmentation", "no voxel is inside the structure");
  const int nx = s.grid.dims[0], ny = s.grid.dims[1], nz = s.grid.dims[2];
  const int px = nx + 2, py = ny + 2, pz = nz + 2;
  // Contoured in voxel-index space (origin 0, spacing 1 after the pad) and mapped to the
  // world with the grid's full transform, direction included.
  vtkNew<vtkImageData> image;
  image->SetDimensions(px, py, pz);
  image->SetOrigin(-1.0, -1.0, -1.0);
  vtkNew<vtkFloatArray> values;
  values->SetNumberOfValues(vtkIdType{px} * py * pz);
  const float background = std::nextafter(s.iso, -1e30f);
  float* out = values->GetPointer(0);
  for (int k = 0; k < pz; ++k)
    for (int j = 0; j < py; ++j)
      for (int i = 0; i < px; ++i) {
        const bool pad = i == 0 || j == 0 || k == 0 || i == px - 1 || j == py - 1 || k == pz - 1;
        *out++ = pad ? std::min(background, s.field[static_cast<std::size_t>(
                                                s.grid.index(std::clamp(i - 1, 0, nx - 1), std::clamp(j - 1, 0, ny - 1),
                                                             std::clamp(k - 1, 0, nz - 1)))])
                     : s.field[static_cast<std::size_t>(s.grid.index(i - 1, j - 1, k - 1))];
      }
  values->SetName("grey");
  image->GetPointData()->SetScalars(values);
  vtkNew<vtkFlyingEdges3D> edges;
  edges->SetInputData(image);
  edges->SetValue(0, s.iso);
  edges->ComputeNormalsOff();
  edges->ComputeGradientsOff();
  edges->ComputeScalarsOff();
  edges->Update();
  auto impl = std::make_unique<Surface::Impl>();
  impl->mesh->DeepCopy(edges->GetOutput());
  const Eigen::Matrix4d world = s.grid.world_from_voxel();
  vtkPoints* points = impl->mesh->GetPoints();
  for (vtkIdType p = 0; points != nullptr && p < points->GetNumberOfPoints(); ++p) {
    double xyz[3];
    points->GetPoint(p, xyz);
    const Eigen::Vector4d w = world * Eigen::Vector4d(xyz[0], xyz[1], xyz[2], 1.0);
    points->SetPoint(p, w[0], w[1], w[2]);
  }
  // A mirrored grid (negative determinant) turns the triangles inside out.
  if (world.block<3, 3>(0, 0).determinant() < 0) {
    vtkCellArray* polys = impl->mesh->GetPolys();
    for (vtkIdType c = 0; c < polys->GetNumberOfCells(); ++c) polys->ReverseCellAtId(c);
  }
  return Surface(std::move(impl));
}

Surface read_surface(const fs::path& path) {
  if (!fs::exists(path)) throw Error(ErrorKind::kIo, "read a surface", path.string(), "no such file");
  auto impl = std::make_unique<Surface::Impl>();
  const std::string ext = extension(path);
  if (ext == ".stl") {
    vtkNew<vtkSTLReader> reader;
    reader->SetFileName(path.c_str());
    reader->Update();
    if (reader->GetErrorCode() != 0) throw Error(ErrorKind::kInvalidData, "read a surface", path.string(), "not a readable STL file");
    impl->mesh->DeepCopy(reader->GetOutput());
  } else if (ext == ".vtp") {
    vtkNew<vtkXMLPolyDataReader> reader;
    reader->SetFileName(path.c_str());
    reader->Update();
    if (reader->GetErrorCode() != 0 || reader->GetOutput()->GetNumberOfPoints() == 0)
      throw Error(ErrorKind::kInvalidData, "read a surface", path.string(), "not a readable VTP file");
    impl->mesh->DeepCopy(reader->GetOutput());
  } else {
    throw Error(ErrorKind::kInvalidArgument, "read a surface", path.string(), "expected a .stl or .vtp file");
  }
  return Surface(std::move(impl));
}

void write_volume_vti(const fs::path& path, const Volume8& v) {
  vtkNew<vtkImageData> image;
  image->SetDimensions(v.dims[0], v.dims[1], v.dims[2]);
  image->SetSpacing(v.spacing[0], v.spacing[1], v.spacing[2]);
  image->SetOrigin(v.offset[0], v.offset[1], v.offset[2]);
  image->SetDirectionMatrix(v.direction.data());
  vtkNew<vtkUnsignedCharArray> values;
  values->SetName("grey");
  values->SetNumberOfValues(static_cast<vtkIdType>(v.voxels.size()));
  std::copy(v.voxels.begin(), v.voxels.end(), values->GetPointer(0));
  image->GetPointData()->SetScalars(values);
  vtkNew<vtkXMLImageDataWriter> writer;
  writer->SetInputData(image);
  writer->SetDataModeToBinary();
  write_atomically(*writer, path, "VTI volume");
}

Volume8 read_volume_vti(const fs::path& path) {
  if (!fs::exists(path)) throw Error(ErrorKind::kIo, "read a VTI volume", path.string(), "no such file");
  vtkNew<vtkXMLImageDataReader> reader;
  reader->SetFileName(path.c_str());
  reader->Update();
  vtkImageData* image = reader->GetOutput();
  vtkDataArray* scalars = image != nullptr ? image->GetPointData()->GetScalars() : nullptr;
  auto* bytes = vtkUnsignedCharArray::SafeDownCast(scalars);
  if (reader->GetErrorCode() != 0 || bytes == nullptr || bytes->GetNumberOfComponents() != 1)
    throw Error(ErrorKind::kInvalidData, "read a VTI volume", path.string(),
                "expected one unsigned char component per voxel");
  Volume8 v;
  int dims[3];
  image->GetDimensions(dims);
  for (int a = 0; a < 3; ++a) {
    v.dims[static_cast<std::size_t>(a)] = dims[a];
    v.spacing[static_cast<std::size_t>(a)] = image->GetSpacing()[a];
    v.offset[static_cast<std::size_t>(a)] = image->GetOrigin()[a];
  }
  const vtkMatrix3x3* d = image->GetDirectionMatrix();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) v.direction[static_cast<std::size_t>(r * 3 + c)] = d->GetElement(r, c);
  v.voxels.assign(bytes->GetPointer(0), bytes->GetPointer(0) + bytes->GetNumberOfValues());
  return v;
}

}  // namespace skinmap
