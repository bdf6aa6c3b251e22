// `stablegrasp product`: a built-in product's mesh written to a file.

#include <iostream>

#include "datasets/mesh_io.h"
#include "pipeline/cli/command.h"
#include "simulation/products.h"

namespace stablegrasp::cli {

Command AddProduct(CLI::App& app) {
  struct Options {
    std::string name, out, unit = "mm";
  };
  auto o = std::make_shared<Options>();
  auto* product = app.add_subcommand("product", "Write a built-in product mesh to a file");
  product->add_option("--name", o->name, "Product name")
      ->required()
      ->check(CLI::IsMember(simulation::BuiltinProductNames()));
  product->add_option("--out", o->out, "Output mesh (.stl, .ply, .obj, .off)")->required();
  product->add_option("--unit", o->unit, "Length unit to write")
      ->check(CLI::IsMember({"mm", "m"}))
      ->capture_default_str();
  return {product, [o] {
            datasets::SaveMesh(o->out, simulation::MakeBuiltinProduct(o->name),
                               datasets::ParseLengthUnit(o->unit));
            std::cout << "wrote " << o->out << "\n";
            return kExitOk;
          }};
}

}  // namespace stablegrasp::cli
